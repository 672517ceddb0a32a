# ingress-nginx. Requests that name a scene (?scene=ID: renders, streams, picks, ladders) go to the
# replica the consistent hash of that id picks, so a stored scene stays resident where its streams
# are. Uploads carry no id yet: they go to any replica (the second Ingress, no hash), which writes
# them to the shared folder, where the owning replica finds them at the first request by id.
apiVersion: networking.k8s.io/v1
kind: Ingress
metadata:
  name: showroom
  annotations:
    nginx.ingress.kubernetes.io/upstream-hash-by: "$arg_scene"
    # Streams are WebSockets that stay open; bodies are glTF scenes.
    nginx.ingress.kubernetes.io/proxy-read-timeout: "3600"
    nginx.ingress.kubernetes.io/proxy-send-timeout: "3600"
    nginx.ingress.kubernetes.io/proxy-body-size: 256m
spec:
  ingressClassName: nginx
  rules:
    - http:
        paths:
          - path: /
            pathType: Prefix
            backend:
              service:
                name: showroom
                port:
                  name: http
---
apiVersion: networking.k8s.io/v1
kind: Ingress
metadata:
  name: showroom-uploads
  annotations:
    nginx.ingress.kubernetes.io/proxy-body-size: 256m
spec:
  ingressClassName: nginx
  rules:
    - http:
        paths:
          - path: /v1/scenes
            pathType: Exact
            backend:
              service:
                name: showroom
                port:
                  name: http

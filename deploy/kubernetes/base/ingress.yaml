# ingress-nginx. Requests that name a scene (?scene=ID: renders, streams, picks, ladders) go to the
# replica the consistent hash of that id picks, so a stored scene stays resident where its streams
# are. Uploads carry no id yet: they go to any replica (the second Ingress, no hash), which writes
# them to the shared folder, where the owning replica finds them at the first request by id.
# ingress-nginx passes the client's Host (showroomd's DNS-rebinding check reads it). The local
# cluster (scripts/cluster.sh) runs nginx with deploy/local/nginx-conf.sh's configuration, made
# from these annotations.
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
    # A request whose replica is gone, refuses the connection, or answers 502/503 (draining) is
    # sent once more (tries 2: at most one retry). nginx's own hash sends it to the replica the
    # ring picks next (scripts/cluster.sh); ingress-nginx's hash-by balancer retries the same
    # endpoint (kubernetes/ingress-nginx#10730), so there the Deployment's preStop sleep and
    # the clients' retries cover a replica going away (docs/deploy.md). non_idempotent:
    # every POST here may be sent twice (an upload is stored under its content hash, a render
    # changes nothing), and a draining replica answers 503 to what it can no longer take.
    nginx.ingress.kubernetes.io/proxy-next-upstream: "error timeout http_502 http_503 non_idempotent"
    nginx.ingress.kubernetes.io/proxy-next-upstream-tries: "2"
    nginx.ingress.kubernetes.io/proxy-connect-timeout: "5"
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
    # As above. The upload's body is buffered by nginx (request buffering on), so a retry resends it.
    nginx.ingress.kubernetes.io/proxy-next-upstream: "error timeout http_502 http_503 non_idempotent"
    nginx.ingress.kubernetes.io/proxy-next-upstream-tries: "2"
    nginx.ingress.kubernetes.io/proxy-connect-timeout: "5"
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

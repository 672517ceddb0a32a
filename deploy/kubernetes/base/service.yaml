apiVersion: v1
kind: Service
metadata:
  name: showroom
spec:
  selector:
    app.kubernetes.io/component: renderer
  ports:
    - name: http
      port: 80
      targetPort: http

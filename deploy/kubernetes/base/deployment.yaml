# The daemons: each renders on its own device (lavapipe on CPU nodes), keeps the scenes it serves
# resident, and shares the uploads through /var/lib/showroom/scenes (--scene-dir) with the others.
apiVersion: apps/v1
kind: Deployment
metadata:
  name: showroom
spec:
  replicas: 2
  selector:
    matchLabels:
      app.kubernetes.io/component: renderer
  template:
    metadata:
      labels:
        app.kubernetes.io/component: renderer
      annotations:
        # With --auth-token-file, /metrics takes a bearer token: give the scrape job a "metrics"
        # line of the tokens Secret (Prometheus: authorization.credentials_file).
        prometheus.io/scrape: "true"
        prometheus.io/port: "8080"
        prometheus.io/path: /metrics
    spec:
      # SIGTERM drains: queued and running renders finish (--drain-timeout-s 30) before the exit.
      # The preStop sleep (5 s) comes first: see the container's lifecycle.
      terminationGracePeriodSeconds: 40
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        fsGroup: 10001
      containers:
        - name: showroomd
          image: showroom
          args:
            - --host=0.0.0.0
            - --port=8080
            - --scene-dir=/var/lib/showroom/scenes
            - --auth-token-file=/etc/showroom/tokens
            - --max-queue-mb=3072
            - --drain-timeout-s=30
          ports:
            - name: http
              containerPort: 8080
          env:
            - name: HOME
              value: /tmp
            - name: MESA_SHADER_CACHE_DIR  # lavapipe's compiled shaders, kept for the pod's life
              value: /tmp/mesa-shader-cache
          resources:
            requests:
              cpu: "2"
              memory: 4Gi
            limits:
              memory: 6Gi
          # /healthz answers from the I/O threads, never behind a render.
          # A terminating pod keeps serving for 5 s before its SIGTERM, while ingress-nginx learns
          # that its endpoint is gone. ingress-nginx's hash-by balancer retries a failed request on
          # the same endpoint, not the next one (kubernetes/ingress-nginx#10730, #11852), so a
          # replica that closed its port before then would cost those requests a 502.
          lifecycle:
            preStop:
              exec:
                command: ["sleep", "5"]
          startupProbe:
            httpGet:
              path: /healthz
              port: http
            periodSeconds: 2
            failureThreshold: 30
          readinessProbe:
            httpGet:
              path: /healthz
              port: http
            periodSeconds: 5
            timeoutSeconds: 2
          livenessProbe:
            httpGet:
              path: /healthz
              port: http
            periodSeconds: 20
            timeoutSeconds: 5
            failureThreshold: 3
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities:
              drop: ["ALL"]
          volumeMounts:
            - name: scenes
              mountPath: /var/lib/showroom/scenes
            - name: tokens
              mountPath: /etc/showroom
              readOnly: true
            - name: tmp
              mountPath: /tmp
      volumes:
        - name: scenes
          persistentVolumeClaim:
            claimName: showroom-scenes
        - name: tokens
          secret:
            secretName: showroom-tokens
        - name: tmp
          emptyDir: {}

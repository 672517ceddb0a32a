apiVersion: apps/v1
kind: Deployment
metadata:
  name: showroom
spec:
  template:
    spec:
      nodeSelector:
        nvidia.com/gpu.present: "true"
      tolerations:
        - key: nvidia.com/gpu
          operator: Exists
          effect: NoSchedule
      containers:
        - name: showroomd
          env:
            - name: NVIDIA_DRIVER_CAPABILITIES  # graphics: the Vulkan ICD
              value: graphics,compute,utility
          resources:
            requests:
              cpu: "1"
            limits:
              nvidia.com/gpu: 1

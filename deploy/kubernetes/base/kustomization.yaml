# The objects both variants share: deploy/kubernetes (CPU nodes, lavapipe) and deploy/kubernetes/gpu.
apiVersion: kustomize.config.k8s.io/v1beta1
kind: Kustomization
commonLabels:
  app.kubernetes.io/name: showroom
resources:
  - deployment.yaml
  - service.yaml
  - scenes-volume.yaml
  - hpa.yaml
  - ingress.yaml
images:
  - name: showroom
    newName: ghcr.io/your-org/showroom
    newTag: 0.1.0

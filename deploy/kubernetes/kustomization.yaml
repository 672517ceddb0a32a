# showroomd on Kubernetes: `kubectl kustomize deploy/kubernetes` renders it offline, `kubectl apply
# -k deploy/kubernetes` applies it; deploy/kubernetes/gpu is the same on GPU nodes. Before
# applying, create the tokens (lines "TOKEN [render|upload|admin]", docs/operations.md, "Authentication and browsers"):
#   kubectl create secret generic showroom-tokens --from-file=tokens=./tokens
# Written for kustomize 2.0 (Debian's kubectl 1.20) and later alike.
apiVersion: kustomize.config.k8s.io/v1beta1
kind: Kustomization
bases:
  - base

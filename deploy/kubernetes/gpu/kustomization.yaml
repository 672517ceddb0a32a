# The same deployment on GPU nodes: one GPU per replica through the NVIDIA device plugin, whose
# container toolkit mounts the driver's Vulkan ICD into the same image.
apiVersion: kustomize.config.k8s.io/v1beta1
kind: Kustomization
bases:
  - ../base
patchesStrategicMerge:
  - gpu-patch.yaml

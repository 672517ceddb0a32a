# The uploads every replica reads and writes (docs/operations.md, "Stored scenes", --scene-dir): ReadWriteMany,
# so pods on different nodes share it (NFS, CephFS, EFS, Filestore ...: set storageClassName).
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: showroom-scenes
spec:
  accessModes: ["ReadWriteMany"]
  resources:
    requests:
      storage: 20Gi

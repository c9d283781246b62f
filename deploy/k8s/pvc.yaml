# The shared volume the shards write to and the merge reads: ReadWriteMany
# (NFS, CephFS, EFS, Filestore, Azure Files...), since the shards run on
# several nodes at once. Set storageClassName to one of your cluster's
# RWX classes (kubectl get storageclass).
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: touchdown-results
spec:
  accessModes: ["ReadWriteMany"]
  resources:
    requests:
      storage: 1Gi
  # storageClassName: nfs-client

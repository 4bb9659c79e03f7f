# The raster folder, mounted read-only by every pod (ReadOnlyMany). Bind it to a volume
# that already holds the rasters -- an NFS export or cloud file share, or a disk restored
# from a snapshot -- e.g. with a PersistentVolume of your own and `volumeName` here; or
# fill it once through a ReadWriteMany claim from a one-off pod (`kubectl cp`).
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: costrasterkit-rasters
  labels:
    app.kubernetes.io/name: costrasterkit
spec:
  accessModes: ["ReadOnlyMany"]
  resources:
    requests:
      storage: 2Gi
  # storageClassName: nfs   # the cluster's default class when left out
  # volumeName: costrasterkit-rasters

# EXAMPLE ONLY, not in kustomization.yaml: a token in a file in git is no secret. Create
# the real one from a fresh random value instead:
#   kubectl create secret generic costrasterkit-token --from-literal=token="$(openssl rand -hex 32)"
apiVersion: v1
kind: Secret
metadata:
  name: costrasterkit-token
  labels:
    app.kubernetes.io/name: costrasterkit
type: Opaque
stringData:
  token: replace-me-with-a-long-random-value
---
# EXAMPLE ONLY, for the object-storage alternative in deployment.yaml.
apiVersion: v1
kind: Secret
metadata:
  name: costrasterkit-s3
  labels:
    app.kubernetes.io/name: costrasterkit
type: Opaque
stringData:
  AWS_ACCESS_KEY_ID: replace-me
  AWS_SECRET_ACCESS_KEY: replace-me
  AWS_REGION: eu-north-1

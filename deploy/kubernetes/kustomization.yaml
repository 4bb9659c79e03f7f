# kubectl apply -k deploy/kubernetes   (after creating the Secret: see secret.example.yaml)
apiVersion: kustomize.config.k8s.io/v1beta1
kind: Kustomization
# namespace: costrasterkit
resources:
  - deployment.yaml
  - service.yaml
  - pdb.yaml
  - hpa.yaml
  - rasters-pvc.yaml
images:
  - name: costrasterkit  # the name deployment.yaml uses
    newName: costrasterkit  # where you pushed the image built from the Dockerfile
    newTag: "0.1.0"
labels:
  - pairs:
      app.kubernetes.io/part-of: costrasterkit
    includeSelectors: false  # selectors stay as written (they cannot change once applied)

# A node drain or upgrade takes at most one pod at a time.
apiVersion: policy/v1
kind: PodDisruptionBudget
metadata:
  name: costrasterkit
  labels:
    app.kubernetes.io/name: costrasterkit
    app.kubernetes.io/component: api
spec:
  maxUnavailable: 1
  selector:
    matchLabels:
      app.kubernetes.io/name: costrasterkit
      app.kubernetes.io/component: api

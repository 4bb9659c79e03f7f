# The pods behind one cluster address. A Service spreads *connections* without looking at
# requests, so by itself it gives the reuse cache round robin's hit ratio: for the routing
# key, put deploy/nginx/costrasterkit.conf (or a gateway that hashes by a header) in front
# (see deploy/README.md).
apiVersion: v1
kind: Service
metadata:
  name: costrasterkit
  labels:
    app.kubernetes.io/name: costrasterkit
    app.kubernetes.io/component: api
spec:
  type: ClusterIP
  selector:
    app.kubernetes.io/name: costrasterkit
    app.kubernetes.io/component: api
  ports:
    - {name: http, port: 8000, targetPort: http, protocol: TCP}

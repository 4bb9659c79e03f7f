# costrasterkit: the HTTP service, 2..6 pods (the HorizontalPodAutoscaler in hpa.yaml owns
# the count). Image: the repository's Dockerfile (kustomization.yaml says which tag).
apiVersion: apps/v1
kind: Deployment
metadata:
  name: costrasterkit
  labels:
    app.kubernetes.io/name: costrasterkit
    app.kubernetes.io/component: api
spec:
  # No `replicas`: the HPA sets it, and an apply would otherwise reset it.
  revisionHistoryLimit: 5
  selector:
    matchLabels:
      app.kubernetes.io/name: costrasterkit
      app.kubernetes.io/component: api
  strategy:
    type: RollingUpdate
    rollingUpdate:
      maxSurge: 1
      maxUnavailable: 0  # a new pod is ready (rasters loaded) before an old one goes
  template:
    metadata:
      labels:
        app.kubernetes.io/name: costrasterkit
        app.kubernetes.io/component: api
    spec:
      automountServiceAccountToken: false  # it never talks to the Kubernetes API
      # SIGTERM comes after preStop (5 s); then in-flight requests get
      # COSTRASTERKIT_GRACEFUL_SHUTDOWN_S (10 s) to finish. 30 s covers both.
      terminationGracePeriodSeconds: 30
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001  # the image's `costrasterkit` user
        runAsGroup: 10001
        fsGroup: 10001
        fsGroupChangePolicy: OnRootMismatch  # no recursive chown of the rasters at each start
        seccompProfile:
          type: RuntimeDefault
      topologySpreadConstraints:  # replicas on different nodes where there are several
        - maxSkew: 1
          topologyKey: kubernetes.io/hostname
          whenUnsatisfiable: ScheduleAnyway
          labelSelector:
            matchLabels:
              app.kubernetes.io/name: costrasterkit
              app.kubernetes.io/component: api
      containers:
        - name: costrasterkit
          image: costrasterkit
          imagePullPolicy: IfNotPresent
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities:
              drop: ["ALL"]
          ports:
            - {name: http, containerPort: 8000, protocol: TCP}
          env:
            - {name: COSTRASTERKIT_HOST, value: "0.0.0.0"}  # the pod's address, for the Service
            - {name: COSTRASTERKIT_PORT, value: "8000"}
            - {name: COSTRASTERKIT_RASTERS, value: /rasters}
            - name: COSTRASTERKIT_TOKEN  # every endpoint but /healthz needs it
              valueFrom:
                secretKeyRef: {name: costrasterkit-token, key: token}
            # Memory: the shipped rasters take about 0.9 GiB once loaded (with landmark
            # tables); the reuse cache is per raster, so 8 rasters x 128 MiB adds at most
            # 1 GiB more, within the 3 GiB limit. Scale both with your rasters.
            - {name: COSTRASTERKIT_ROUTE_CACHE_BYTES, value: "134217728"}
            # One process, two threads (= the CPU limit): the pod's reuse cache stays in
            # one process, so the routing key still finds its tree (see deploy/README.md).
            - {name: COSTRASTERKIT_REQUEST_THREADS, value: "2"}
            # Landmark tables (memory-mapped) and, because the package folder is read-only,
            # numba's kernels: the service copies those compiled into the image here at
            # start-up (numba needs a writable cache folder even to read them).
            - {name: COSTRASTERKIT_CACHE_DIR, value: /var/cache/costrasterkit}
            # -- Alternative: rasters from object storage instead of the volume --------
            # (*.tif right under the prefix; see deploy/README.md, "Rasters from object storage")
            # - {name: COSTRASTERKIT_RASTERS, value: "s3://bucket/prefix"}
            # - name: AWS_ACCESS_KEY_ID
            #   valueFrom: {secretKeyRef: {name: costrasterkit-s3, key: AWS_ACCESS_KEY_ID}}
            # - name: AWS_SECRET_ACCESS_KEY
            #   valueFrom: {secretKeyRef: {name: costrasterkit-s3, key: AWS_SECRET_ACCESS_KEY}}
            # - name: AWS_REGION
            #   valueFrom: {secretKeyRef: {name: costrasterkit-s3, key: AWS_REGION}}
            # - name: AWS_ENDPOINT_URL  # for S3-compatible stores (MinIO, Ceph, ...)
            #   valueFrom: {secretKeyRef: {name: costrasterkit-s3, key: AWS_ENDPOINT_URL, optional: true}}
            # ...and drop the `rasters` volume and its mount below.
          resources:
            requests: {cpu: "1", memory: 1536Mi}
            limits: {cpu: "2", memory: 3Gi}
          # Nothing listens until the rasters are loaded and the kernels are warm; allow
          # 5 minutes for that (a kernel compilation on a new CPU, large rasters).
          startupProbe:
            httpGet: {path: /healthz, port: http}
            periodSeconds: 5
            timeoutSeconds: 3
            failureThreshold: 60
          livenessProbe:
            httpGet: {path: /healthz, port: http}  # open: needs no token
            periodSeconds: 20
            timeoutSeconds: 5
            failureThreshold: 3
          # /readyz needs the token, and an httpGet probe cannot take a header from a
          # Secret: so the probe is a small exec that sends it.
          readinessProbe:
            exec:
              command:
                - python
                - -c
                - "import os, urllib.request as u; u.urlopen(u.Request('http://127.0.0.1:8000/readyz', headers={'Authorization': 'Bearer ' + os.environ['COSTRASTERKIT_TOKEN']}), timeout=4)"
            periodSeconds: 10
            timeoutSeconds: 5
            failureThreshold: 3
          lifecycle:
            preStop:  # let the Service drop this pod before it stops taking connections
              exec:
                command: ["sleep", "5"]
          volumeMounts:
            - {name: rasters, mountPath: /rasters, readOnly: true}
            - {name: tmp, mountPath: /tmp}
            - {name: cache, mountPath: /var/cache/costrasterkit}
      volumes:
        # The rasters (*.tif, *.layers stacks, profiles/) on a volume shared read-only by
        # every pod: see rasters-pvc.yaml. To serve the rasters baked into the image
        # instead, drop this volume and its mount and set COSTRASTERKIT_RASTERS=/app/rasters.
        - name: rasters
          persistentVolumeClaim:
            claimName: costrasterkit-rasters
            readOnly: true
        - name: tmp
          emptyDir: {sizeLimit: 256Mi}
        - name: cache
          emptyDir: {sizeLimit: 256Mi}

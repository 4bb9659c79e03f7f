# Two replicas of costrasterkit behind nginx, on one Docker host:
#
#   COSTRASTERKIT_TOKEN="$(openssl rand -hex 32)" docker compose -f deploy/compose.yaml up -d --build
#
# nginx (deploy/nginx/costrasterkit.conf) sends each request by its routing key to the
# replica holding the search tree for it, and retries on the other one when a replica is
# down. NOT RUN on the machines this was written on (no Docker engine there); its nginx
# configuration is tested with a real nginx by tests/test_deploy_nginx.py.
name: costrasterkit

x-replica: &replica
  build:
    context: ..  # the repository, with its Dockerfile
  image: costrasterkit:local
  environment:
    COSTRASTERKIT_TOKEN: ${COSTRASTERKIT_TOKEN:?set COSTRASTERKIT_TOKEN to a long random value}
    COSTRASTERKIT_RASTERS: /app/rasters
  volumes:
    # the repository's rasters/ unless COSTRASTERKIT_RASTERS_DIR names another folder
    - ${COSTRASTERKIT_RASTERS_DIR:-../rasters}:/app/rasters:ro
  expose: ["8000"]  # to nginx only: no port published on the host
  restart: unless-stopped
  stop_grace_period: 20s  # in-flight requests get COSTRASTERKIT_GRACEFUL_SHUTDOWN_S (10 s)
  deploy:
    resources:
      limits: {memory: 3g}
  healthcheck:
    # Ready, not just alive: /readyz (rasters loaded) needs the token.
    test: ["CMD", "python", "-c", "import os, urllib.request as u; u.urlopen(u.Request('http://127.0.0.1:8000/readyz', headers={'Authorization': 'Bearer ' + os.environ['COSTRASTERKIT_TOKEN']}), timeout=4)"]
    interval: 15s
    timeout: 5s
    retries: 3
    start_period: 120s  # numba compiles again when the host's CPU differs from the build's

services:
  # Two services, not `deploy.replicas: 2`: nginx's consistent hash needs a stable name
  # for each replica (one name resolving to both would give them the same ring points).
  replica-1: *replica
  replica-2: *replica

  nginx:
    image: nginx:1.28-alpine
    depends_on:
      replica-1: {condition: service_healthy}
      replica-2: {condition: service_healthy}
    volumes:
      - ./nginx/costrasterkit.conf:/etc/nginx/conf.d/default.conf:ro
    ports:
      # loopback unless told: COSTRASTERKIT_PUBLISH=0.0.0.0:8080 lets other hosts in
      - ${COSTRASTERKIT_PUBLISH:-127.0.0.1:8080}:8080
    restart: unless-stopped
    healthcheck:
      test: ["CMD", "wget", "-q", "-O", "/dev/null", "http://127.0.0.1:8080/healthz"]
      interval: 15s
      timeout: 5s
      retries: 3

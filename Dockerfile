# costrasterkit: serves the cost rasters in /app/rasters on port 8000.
# Multi-stage: dependencies are installed into a venv in the build stage, then copied.
FROM python:3.12-slim AS build
ENV PIP_NO_CACHE_DIR=1 PIP_DISABLE_PIP_VERSION_CHECK=1
RUN python -m venv /opt/venv
WORKDIR /src
COPY pyproject.toml README.md ./
COPY service ./service
RUN /opt/venv/bin/pip install .

FROM python:3.12-slim
RUN useradd --system --uid 10001 --home-dir /app costrasterkit
COPY --from=build /opt/venv /opt/venv
COPY rasters /app/rasters
ENV PATH=/opt/venv/bin:$PATH \
    COSTRASTERKIT_RASTERS=/app/rasters \
    COSTRASTERKIT_HOST=0.0.0.0 \
    COSTRASTERKIT_PORT=8000
# Compile the numba kernels once into the image (the package's engine/__pycache__), so a
# container's first start and first request do not wait for the compiler (a cold cache
# costs tens of seconds). At run time the package is read-only (non-root user, and
# `docker run --read-only --tmpfs /tmp` works): the service then copies these kernels to
# COSTRASTERKIT_CACHE_DIR/numba (default /tmp/costrasterkit-<uid>) and points
# NUMBA_CACHE_DIR there, since numba needs a writable folder even to read its cache.
RUN python -c "from service.engine.warm import warm_up; warm_up()"
WORKDIR /app
USER costrasterkit
EXPOSE 8000
HEALTHCHECK --interval=30s --timeout=5s --start-period=30s --retries=3 \
  CMD python -c "import urllib.request,sys; sys.exit(0 if urllib.request.urlopen('http://127.0.0.1:8000/healthz', timeout=4).status == 200 else 1)"
CMD ["costrasterkit", "serve"]

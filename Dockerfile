# One image for every service and the live view; docker-compose.yml picks the command.
#   with a registry:  docker build -t racecar-zenoh:0.1.0 .
#   offline:          a base made from Debian packages and wheels built on the host (docs/operating/docker.md):
#                     docker build --build-arg BASE=racecar-base:bookworm -t racecar-zenoh:0.1.0 .
ARG BASE=python:3.11-slim
FROM ${BASE}
# Debian's own python3 has no `python` and refuses pip outside a venv: one venv, on either base.
RUN python3 -m venv /opt/venv
ENV PATH=/opt/venv/bin:$PATH PYTHONUNBUFFERED=1 RACECAR_CONNECT=tcp/router:7447
WORKDIR /app
COPY docker/wheels/ /wheels/
COPY pyproject.toml README.md ./
COPY schemas ./schemas
COPY runtime ./runtime
COPY services ./services
COPY racecar ./racecar
COPY maps ./maps
# The services' dependencies and the view's only: no plots, progress bars or test tools in the image.
# Wheels given (docker/wheels/*.whl): install from them alone, the project's own wheel among them.
RUN if ls /wheels/*.whl >/dev/null 2>&1; then \
        pip install --no-cache-dir --no-index --find-links /wheels 'racecar-zenoh[view]'; \
    else \
        pip install --no-cache-dir '.[view]'; \
    fi && rm -rf /wheels
# numba's kernels compiled into the image, so a container's first start only loads them.
RUN python -m racecar.stack.compile_kernels
# SIGTERM from `docker compose stop` reaches the Python process directly (exec form, no shell).
CMD ["python", "-m", "services.sim", "--help"]

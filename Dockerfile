# One image for every service; docker-compose.yml picks the command.
FROM python:3.11-slim
WORKDIR /app
COPY pyproject.toml README.md ./
COPY schemas ./schemas
COPY runtime ./runtime
COPY services ./services
COPY racecar ./racecar
# The services' dependencies only: no plots, progress bars or test tools in the image.
RUN pip install --no-cache-dir .
# Services find the router by this endpoint (compose sets it too).
ENV RACECAR_CONNECT=tcp/router:7447 PYTHONUNBUFFERED=1
# SIGTERM from `docker compose stop` reaches the Python process directly (exec form).
CMD ["python", "-m", "services.sim", "--help"]

# The rollout worker: the embedded simulator only (no torch, no ai2thor).
#   docker build -f docker/simworker.Dockerfile -t foresight-simworker .
#   docker run --rm foresight-simworker --redis redis://:PASSWORD@redis-host:6379/0 --concurrency 1
# Scale by running more containers (one consumer each), on as many machines as you like.
FROM python:3.11-slim AS build
WORKDIR /src
COPY pyproject.toml README.md ./
COPY services ./services
COPY clients ./clients
COPY loadtest ./loadtest
# Core dependencies only: the inference/vllm/thor extras are not installed.
RUN pip install --no-cache-dir --prefix=/install .

FROM python:3.11-slim
ENV PYTHONUNBUFFERED=1 \
    PYTHONDONTWRITEBYTECODE=1 \
    FORESIGHT_WORKER_BACKEND=embedded
COPY --from=build /install /usr/local
RUN useradd --system --uid 10001 foresight
USER foresight
# SIGTERM (docker stop) lets the worker finish its in-flight job and leave the group cleanly
# within its 10 s shutdown grace; compose.yaml gives it a 20 s stop_grace_period so that
# docker does not SIGKILL it first.
STOPSIGNAL SIGTERM
ENTRYPOINT ["python", "-m", "services.simworker"]
CMD ["--redis", "redis://redis:6379/0"]

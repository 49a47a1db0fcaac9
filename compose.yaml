# The GPU box (the paper used one A6000): Redis, the planner, the GPU inference service and a
# pool of simulator workers. `docker compose up --scale simworker=8` sets the pool size.
# Models are mounted from ./models (never downloaded at start-up): see docs/inference.md.

services:
  redis:
    image: redis:7-alpine
    # Jobs are worthless after a plan's deadline: no persistence, and never evict silently.
    command: ["redis-server", "--save", "", "--appendonly", "no", "--maxmemory-policy", "noeviction"]
    healthcheck:
      test: ["CMD", "redis-cli", "ping"]
      interval: 5s
      timeout: 2s
      retries: 10

  inference:
    build:
      context: .
      dockerfile: docker/inference.Dockerfile
    environment:
      FORESIGHT_PROPOSER_BACKEND: vllm
      FORESIGHT_DETECTOR_BACKEND: detr
      FORESIGHT_LLAVA_PATH: /models/llava-1.5-13b-w4a16
      FORESIGHT_DETR_PATH: /models/detr-resnet-50
      HF_HUB_OFFLINE: "1"
    volumes:
      - ./models:/models:ro
    ipc: host
    deploy:
      resources:
        reservations:
          devices:
            - driver: nvidia
              count: 1
              capabilities: [gpu]

  planner:
    build:
      context: .
      dockerfile: docker/planner.Dockerfile
    ports:
      - "8000:8000"
    environment:
      FORESIGHT_EXECUTOR: redis
      FORESIGHT_REDIS_URL: redis://redis:6379/0
      FORESIGHT_PROPOSER: http
      FORESIGHT_DETECTOR: http
      FORESIGHT_INFERENCE_URL: http://inference:8001
      FORESIGHT_INFERENCE_FALLBACK: "true"
    depends_on:
      redis:
        condition: service_healthy
      inference:
        condition: service_started

  simworker:
    build:
      context: .
      dockerfile: docker/simworker.Dockerfile
    command: ["--redis", "redis://redis:6379/0", "--concurrency", "1"]
    environment:
      FORESIGHT_WORKER_BACKEND: embedded
    stop_grace_period: 20s
    depends_on:
      redis:
        condition: service_healthy
    deploy:
      replicas: 4

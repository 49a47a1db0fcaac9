# The planner: POST /plan, scoring and the method logic. No torch: it talks to the inference
# service over HTTP and to simulator workers through Redis.
#   docker build -f docker/planner.Dockerfile -t foresight-planner .
#   docker run -p 8000:8000 -e FORESIGHT_EXECUTOR=redis -e FORESIGHT_REDIS_URL=redis://redis:6379/0 \
#     foresight-planner
FROM python:3.11-slim AS build
WORKDIR /src
COPY pyproject.toml README.md ./
COPY services ./services
COPY clients ./clients
COPY loadtest ./loadtest
RUN pip install --no-cache-dir --prefix=/install .

FROM python:3.11-slim
ENV PYTHONUNBUFFERED=1 \
    PYTHONDONTWRITEBYTECODE=1 \
    FORESIGHT_HOST=0.0.0.0 \
    FORESIGHT_PORT=8000
COPY --from=build /install /usr/local
RUN useradd --system --uid 10001 foresight
USER foresight
EXPOSE 8000
HEALTHCHECK --interval=10s --timeout=3s --start-period=20s \
  CMD python -c "import urllib.request,sys; sys.exit(urllib.request.urlopen('http://127.0.0.1:8000/healthz').status != 200)"
ENTRYPOINT ["foresight", "planner"]
CMD []

# The GPU inference service: /v1/propose (LLaVA via vLLM or transformers) and /v1/detect (DETR).
#   docker build -f docker/inference.Dockerfile -t foresight-inference .
#   docker run --gpus all --ipc=host -p 8001:8001 \
#     -v /models:/models:ro -v vllm-cache:/root/.cache/vllm \
#     -e FORESIGHT_LLAVA_PATH=/models/llava-1.5-13b-w4a16 -e FORESIGHT_DETR_PATH=/models/detr-resnet-50 \
#     foresight-inference
# Models are mounted, never downloaded at start-up (HF_HUB_OFFLINE=1). See docs/inference.md.
FROM vllm/vllm-openai:v0.32.0

ENV PYTHONUNBUFFERED=1 \
    PYTHONDONTWRITEBYTECODE=1 \
    HF_HUB_OFFLINE=1 \
    FORESIGHT_INFERENCE_HOST=0.0.0.0 \
    FORESIGHT_INFERENCE_PORT=8001 \
    FORESIGHT_PROPOSER_BACKEND=vllm \
    FORESIGHT_DETECTOR_BACKEND=detr \
    FORESIGHT_DEVICE=cuda

WORKDIR /opt/foresight
COPY pyproject.toml README.md ./
COPY services ./services
COPY clients ./clients
COPY loadtest ./loadtest
# vLLM pins torch, transformers (<5.20 for 0.32), fastapi and pydantic: freeze what the base image
# has and install our package under those constraints so that nothing of vLLM's moves.
# bitsandbytes serves the transformers backend's 4-bit path (FORESIGHT_PROPOSER_BACKEND=transformers).
RUN pip list --format=freeze > /tmp/vllm-constraints.txt \
 && pip install --no-cache-dir -c /tmp/vllm-constraints.txt ".[inference,vllm]" "bitsandbytes>=0.45" \
 && python -c "import vllm, transformers, services.inference.app; print(vllm.__version__, transformers.__version__)"

EXPOSE 8001
HEALTHCHECK --interval=15s --timeout=3s --start-period=600s \
  CMD python -c "import urllib.request,sys; sys.exit(urllib.request.urlopen('http://127.0.0.1:8001/readyz').status != 200)"
ENTRYPOINT ["foresight", "inference"]
CMD []

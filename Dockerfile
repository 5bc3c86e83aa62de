# nope_pl on a CUDA machine. Build: docker build -t nope_pl .
# Run:   docker run --gpus all -v $PWD/data:/app/data -v $PWD/runs:/app/runs nope_pl \
#          python -m nope_pl fit --config configs/paper.yaml
FROM nvidia/cuda:12.4.1-cudnn-runtime-ubuntu22.04

ENV DEBIAN_FRONTEND=noninteractive PYTHONUNBUFFERED=1 PIP_NO_CACHE_DIR=1
RUN apt-get update && apt-get install -y --no-install-recommends \
        python3 python3-venv python3-pip libegl1 libgl1 libegl-mesa0 libgl1-mesa-dri \
    && rm -rf /var/lib/apt/lists/*

WORKDIR /app
COPY pyproject.toml README.md LICENSE ./
COPY nope_pl ./nope_pl
COPY configs ./configs
COPY scripts ./scripts
RUN python3 -m pip install "torch==2.13.0" && python3 -m pip install ".[dev]"

CMD ["python3", "-m", "nope_pl", "--help"]

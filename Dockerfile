# The fuzzyride image: API (`fuzzyride serve --no-worker`) and worker (`fuzzyride worker`).
FROM python:3.11-slim

ENV PYTHONDONTWRITEBYTECODE=1 \
    PYTHONUNBUFFERED=1 \
    PIP_NO_CACHE_DIR=1 \
    PIP_DISABLE_PIP_VERSION_CHECK=1

# libgomp1: numba's OpenMP threading layer. Without it numba falls back to its workqueue layer,
# which aborts when two threads of a run (--workers 2) call its parallel kernels at once.
RUN apt-get update -qq \
    && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends libgomp1 \
    && rm -rf /var/lib/apt/lists/*

WORKDIR /srv/fuzzyride
# The dependencies in a layer of their own, from pyproject.toml alone: a change of the code
# rebuilds only the layers below (the package itself, without its dependencies).
COPY pyproject.toml ./
RUN python -c "import tomllib; print('\n'.join(tomllib.load(open('pyproject.toml', 'rb'))['project']['dependencies']))" > /tmp/requirements.txt \
    && pip install -r /tmp/requirements.txt \
    && rm /tmp/requirements.txt
COPY README.md ./
COPY app ./app
COPY worker ./worker
RUN pip install --no-deps . \
    && useradd --create-home --uid 10001 fuzzyride \
    && mkdir -p /data /cache/numba \
    && chown -R fuzzyride /data /cache
COPY frontend ./frontend

USER fuzzyride
ENV FUZZYRIDE_DATA_DIR=/data \
    FUZZYRIDE_FRONTEND_DIR=/srv/fuzzyride/frontend \
    NUMBA_CACHE_DIR=/cache/numba

# The numba kernels of a quarter-car job compiled into the image's cache (NUMBA_CACHE_DIR), by a
# run of the quick preset: a new container's first job (each worker's, each CLI run's) then loads
# them instead of compiling them (about 12 s of 2 cores). Where the image runs on another CPU than
# the one it was built on, numba sees its cache does not fit and compiles them again.
RUN fuzzyride run preset:quick --workers 2 --quiet --out /tmp/warm-up && rm -rf /tmp/warm-up

EXPOSE 8000
# Standalone (no compose): the embedded default needs a redis-server, which this image lacks;
# give it FUZZYRIDE_REDIS_URL.
CMD ["fuzzyride", "serve", "--host", "0.0.0.0", "--port", "8000"]

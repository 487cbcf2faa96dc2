# backhoe-planner service image. Build: docker build -t backhoe-planner .
# Run:   docker run --rm -p 8000:8000 backhoe-planner
FROM python:3.11-slim

ENV PYTHONDONTWRITEBYTECODE=1 \
    PYTHONUNBUFFERED=1 \
    PIP_NO_CACHE_DIR=1

WORKDIR /app
COPY pyproject.toml README.md ./
COPY planning ./planning
COPY application ./application
COPY service ./service
COPY backhoe_cli ./backhoe_cli
RUN pip install . \
    && useradd --system --uid 10001 --home-dir /app planner \
    && chown -R planner /app

USER planner
EXPOSE 8000
HEALTHCHECK --interval=30s --timeout=3s --start-period=20s \
    CMD python -c "import urllib.request,sys; sys.exit(urllib.request.urlopen('http://127.0.0.1:8000/healthz', timeout=2).status != 200)"
# The machine files (planning/models), the scenarios (application/scenarios.toml) and the page at / (service/page) are package data; `backhoe` (backhoe_cli/) is installed for one-off runs:
#   docker run --rm backhoe-planner backhoe plan --scenario paper-digging
CMD ["uvicorn", "service.app:app", "--http", "service.protocol:ServiceProtocol", "--host", "0.0.0.0", "--port", "8000", "--no-access-log"]

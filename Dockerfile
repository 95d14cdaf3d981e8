# One image for every process of the platform (backend, control runtime, device simulator); the
# compose file picks the command. Frontend built in a Node stage, served by the backend.
FROM node:20-bookworm-slim AS frontend
WORKDIR /src/frontend
COPY frontend/package.json frontend/package-lock.json ./
RUN npm ci --no-audit --no-fund
COPY frontend/ ./
RUN npm run build

FROM python:3.11-slim-bookworm
WORKDIR /app
COPY pyproject.toml README.md ./
COPY backend/ backend/
COPY controllers/ controllers/
COPY devices/ devices/
COPY migrations/ migrations/
COPY alembic.ini ./
# editable: alembic.ini and migrations/ are found next to the packages, as in a checkout
RUN pip install --no-cache-dir -e .
COPY --from=frontend /src/frontend/dist /app/frontend/dist
ENV REHAB_DATA_DIR=/data REHAB_FRONTEND_DIST=/app/frontend/dist PYTHONUNBUFFERED=1 OPENBLAS_NUM_THREADS=1
VOLUME /data

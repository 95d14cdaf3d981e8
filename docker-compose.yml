# A deployment of the platform: PostgreSQL, a Zenoh router (the official image), the backend, and one
# simulator of each device kind with its control runtime, all configured by environment. `docker compose up --build`,
# then open http://localhost:8000 (the demo password is printed in the backend's log).
x-rehab-env: &rehab-env
  REHAB_ENVIRONMENT: production
  REHAB_SECRET_KEY: ${REHAB_SECRET_KEY:?set REHAB_SECRET_KEY to a long random string}
  REHAB_DATABASE_URL: postgresql://rehab:${POSTGRES_PASSWORD:-rehab}@postgres:5432/rehab
  REHAB_ZENOH_MODE: client
  REHAB_ZENOH_LISTEN: ""
  REHAB_ZENOH_CONNECT: tcp/zenoh:7447
  REHAB_DEVICE_IDS: pvsed-1,end-effector-1,cable-arm-1

services:
  postgres:
    image: postgres:15
    environment:
      POSTGRES_USER: rehab
      POSTGRES_PASSWORD: ${POSTGRES_PASSWORD:-rehab}
      POSTGRES_DB: rehab
    volumes: [pgdata:/var/lib/postgresql/data]
    healthcheck:
      test: ["CMD-SHELL", "pg_isready -U rehab -d rehab"]
      interval: 2s
      retries: 30

  zenoh:
    image: eclipse/zenoh:1.10.2
    command: ["--listen", "tcp/0.0.0.0:7447", "--no-multicast-scouting"]

  backend:
    build: .
    command: ["uvicorn", "--factory", "backend.app:create_app", "--host", "0.0.0.0", "--port", "8000"]
    environment:
      <<: *rehab-env
      REHAB_HTTP_HOST: 0.0.0.0
      REHAB_DEMO_PASSWORD: ${REHAB_DEMO_PASSWORD:-}
    ports: ["8000:8000"]
    volumes: [data:/data]
    depends_on:
      postgres: {condition: service_healthy}
      zenoh: {condition: service_started}

  sim-pvsed-1:
    build: .
    command: ["python", "-m", "devices.sim", "pvsed", "--id", "pvsed-1", "--patient", "moderate"]
    environment: *rehab-env
    depends_on: [zenoh]

  runtime-pvsed-1:
    build: .
    command: ["python", "-m", "controllers.runtime", "--device", "pvsed-1"]
    environment: *rehab-env
    volumes: [data:/data]
    depends_on: [zenoh]

  sim-end-effector-1:
    build: .
    command: ["python", "-m", "devices.sim", "end_effector", "--id", "end-effector-1", "--patient", "moderate"]
    environment: *rehab-env
    depends_on: [zenoh]

  runtime-end-effector-1:
    build: .
    command: ["python", "-m", "controllers.runtime", "--device", "end-effector-1"]
    environment: *rehab-env
    volumes: [data:/data]
    depends_on: [zenoh]

  sim-cable-arm-1:
    build: .
    command: ["python", "-m", "devices.sim", "cable_arm", "--id", "cable-arm-1", "--patient", "moderate"]
    environment: *rehab-env
    depends_on: [zenoh]

  runtime-cable-arm-1:
    build: .
    command: ["python", "-m", "controllers.runtime", "--device", "cable-arm-1"]
    environment: *rehab-env
    volumes: [data:/data]
    depends_on: [zenoh]

volumes:
  pgdata:
  data:

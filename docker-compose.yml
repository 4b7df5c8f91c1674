# TrackVib scale-out: API + Dask scheduler + N workers + PostgreSQL, one image, shared results.
#
#   echo "POSTGRES_PASSWORD=$(openssl rand -hex 16)" > .env     # never commit .env
#   docker compose up -d --scale worker=4
#   scripts/compose_smoke.sh        # operator's check: up, health, one job, scale the workers
#   docker compose exec api trackvib users add alice   # prints the API key once
#
# The API binds 0.0.0.0 inside its container, so API keys are required. Only the API port is
# published, and only on the host's loopback; the Dask scheduler (which runs pickled code
# unauthenticated) and PostgreSQL are reachable on the compose network only.
name: trackvib

x-trackvib: &trackvib
  build: .
  image: trackvib:latest
  restart: unless-stopped
  volumes:
    - results:/data
  environment: &env
    TRACKVIB_DATA_DIR: /data
    DASK_SCHEDULER_ADDRESS: tcp://scheduler:8786

# The database URL (with its password) goes to the services that open the database, the API
# and the workers; the Dask scheduler never touches it and does not get it (not even inside the
# tasks: a worker reads the URL from this environment, the API does not send it along).
x-db: &db-env
  <<: *env
  TRACKVIB_DB_URL: postgresql://trackvib:${POSTGRES_PASSWORD:?set POSTGRES_PASSWORD in .env}@db:5432/trackvib

services:
  db:
    image: postgres:15
    restart: unless-stopped
    environment:
      POSTGRES_USER: trackvib
      POSTGRES_DB: trackvib
      POSTGRES_PASSWORD: ${POSTGRES_PASSWORD:?set POSTGRES_PASSWORD in .env}
    volumes:
      - pgdata:/var/lib/postgresql/data
    healthcheck:
      test: ["CMD-SHELL", "pg_isready -U trackvib -d trackvib"]
      interval: 5s
      timeout: 3s
      retries: 20

  scheduler:
    <<: *trackvib
    command: ["dask", "scheduler", "--host", "0.0.0.0", "--port", "8786", "--no-dashboard"]
    expose:
      - "8786"
    healthcheck:
      test: ["CMD", "python", "-c", "import socket; socket.create_connection(('127.0.0.1', 8786), 3)"]
      interval: 5s
      timeout: 5s
      retries: 20

  worker:
    <<: *trackvib
    command: ["dask", "worker", "tcp://scheduler:8786", "--nthreads", "1", "--nworkers", "1", "--no-dashboard"]
    environment: *db-env
    depends_on:
      scheduler:
        condition: service_healthy
      db:
        condition: service_healthy
    healthcheck:
      test: ["CMD", "python", "-c", "import socket, sys, distributed; c = distributed.Client('tcp://scheduler:8786', timeout=5); me = socket.gethostbyname(socket.gethostname()); sys.exit(0 if any(w['host'] == me for w in c.scheduler_info(n_workers=-1)['workers'].values()) else 1)"]
      interval: 15s
      timeout: 10s
      retries: 10

  api:
    <<: *trackvib
    command: ["trackvib", "serve", "--host", "0.0.0.0", "--port", "8000"]
    environment: *db-env
    ports:
      - "127.0.0.1:8000:8000"
    depends_on:
      scheduler:
        condition: service_healthy
      db:
        condition: service_healthy
    healthcheck:
      test: ["CMD", "python", "-c", "import sys, httpx; sys.exit(0 if httpx.get('http://127.0.0.1:8000/api/v1/health', timeout=3).json()['status'] == 'ok' else 1)"]
      interval: 10s
      timeout: 5s
      retries: 12

volumes:
  results:
  pgdata:

# The layout as containers: PostGIS, a broker serving the queue of studies,
# a collector and N workers on one private network, every link with CURVE
# keys that the `keys` service writes once into a volume.
#
#   docker compose -f compose/compose.yaml -p resil up -d --scale worker=8
#   docker compose -f compose/compose.yaml -p resil run --rm cli resil submit studies/default.json
#   docker compose -f compose/compose.yaml -p resil run --rm cli resil studies
#
# The image is built from compose/Containerfile. The database password is a
# secret in two forms, which you write once (compose/README.md):
#   compose/secrets/db_password   the password, one line (for PostGIS)
#   compose/secrets/pgpass        *:*:*:resil:PASSWORD (a libpq password file)
# The services log in as the database's owner here, which also applies the
# migrations; across machines give them writer logins (docs/security.md).

x-resil: &resil
  image: resil:latest
  build:
    context: ..
    dockerfile: compose/Containerfile
  environment:
    PGHOST: db
    PGDATABASE: resil
    PGUSER: resil
    RESIL_PGPASS_SECRET: /run/secrets/pgpass
  secrets: [pgpass]
  volumes:
    - keys:/keys:ro
  networks: [resil]
  restart: on-failure

services:
  db:
    image: postgis/postgis:15-3.4
    environment:
      POSTGRES_DB: resil
      POSTGRES_USER: resil
      POSTGRES_PASSWORD_FILE: /run/secrets/db_password
    secrets: [db_password]
    volumes:
      - pgdata:/var/lib/postgresql/data
    networks: [resil]
    healthcheck:
      test: ["CMD-SHELL", "pg_isready -U resil -d resil"]
      interval: 5s
      timeout: 3s
      retries: 20
    restart: unless-stopped

  # Writes the certificates once (resil keygen never overwrites): one for
  # the broker, the collector and the workers (the replicas share one).
  keys:
    image: resil:latest
    build:
      context: ..
      dockerfile: compose/Containerfile
    user: "0"
    command:
      - sh
      - -ec
      - |
        cd /keys
        [ -f broker.key_secret ] || resil keygen broker broker
        [ -f collector.key_secret ] || resil keygen collector collector
        [ -f worker.key_secret ] || resil keygen worker worker
        mkdir -p allow && cp collector.key worker.key allow/
        chown -R resil:resil /keys
    volumes:
      - keys:/keys
    restart: "no"

  broker:
    <<: *resil
    command: ["resil-broker", "--bind", "tcp://*:5555", "--quiet",
              "--cert", "/keys/broker.key_secret", "--allow", "/keys/allow"]
    depends_on:
      db: {condition: service_healthy}
      keys: {condition: service_completed_successfully}

  collector:
    <<: *resil
    command: ["resil-collector", "--broker", "tcp://broker:5555",
              "--bind", "tcp://*:5556", "--advertise", "tcp://collector:5556",
              "--cert", "/keys/collector.key_secret", "--allow", "/keys/allow",
              "--broker-key", "/keys/broker.key"]
    depends_on: [broker]

  worker:
    <<: *resil
    command: ["resil-worker", "--drain", "--broker", "tcp://broker:5555",
              "--cert", "/keys/worker.key_secret", "--broker-key", "/keys/broker.key"]
    # docker stop sends SIGTERM: the worker finishes its units first.
    stop_grace_period: 5m
    depends_on: [broker, collector]
    deploy:
      replicas: 2

  # For the command line: resil submit / studies / cancel / report.
  cli:
    <<: *resil
    command: ["resil", "studies"]
    working_dir: /opt/resil/share/resil
    profiles: [cli]
    restart: "no"

networks:
  resil: {}

volumes:
  pgdata: {}
  keys: {}

secrets:
  db_password:
    file: ./secrets/db_password
  pgpass:
    file: ./secrets/pgpass

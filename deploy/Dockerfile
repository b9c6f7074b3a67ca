# syntax=docker/dockerfile:1
# tasguard container image. Build from the repository root (BuildKit: Docker >= 23, or
# podman/buildah):
#   docker build -f deploy/Dockerfile -t tasguard:0.1.0 .
# Run (the token is required on 0.0.0.0; see deploy/README.md):
#   docker run -d --name tasguard-thales -p 50051:50051 \
#     -v tasguard-thales:/var/lib/tasguard \
#     -v /etc/tasguard/thales.token:/run/secrets/tasguard-token:ro \
#     -e TASGUARD_TOKEN_FILE=/run/secrets/tasguard-token tasguard:0.1.0

# ---- build: the same command as the CI release build -----------------------------------
# The release profile has no DWARF (Cargo.toml; the symbol table stays, so perf and panics
# still name functions). The objcopy steps are kept so that a build with line tables
# (`--profile profiling`, or a release profile changed locally) still ships lean: the DWARF
# then stays in this stage as /debug/tasguard.debug (linked by .gnu_debuglink).
FROM rust:1-slim-bookworm AS builder
WORKDIR /src
# Only what the build reads (deploy/Dockerfile.dockerignore keeps target/, .venv/ and .git/
# out of the context). protoc is not needed: build.rs compiles proto/ with protox. config/ holds the embedded default instrument
# and web/dist the embedded console;
# benches/ must exist because Cargo.toml declares [[bench]] targets.
COPY Cargo.toml Cargo.lock build.rs ./
COPY proto ./proto
COPY config ./config
COPY benches ./benches
COPY src ./src
# The operator console is embedded (include_bytes! in src/server/console.rs): its built bundle.
COPY web ./web
RUN --mount=type=cache,target=/usr/local/cargo/registry \
    --mount=type=cache,target=/usr/local/cargo/git \
    --mount=type=cache,target=/src/target \
    cargo build --release --locked \
    && install -d /out/usr/local/bin /debug \
    && objcopy --only-keep-debug target/release/tasguard /debug/tasguard.debug \
    && objcopy --strip-debug --add-gnu-debuglink=/debug/tasguard.debug \
       target/release/tasguard /out/usr/local/bin/tasguard \
    && chmod 0755 /out/usr/local/bin/tasguard \
    && install -d -m 0750 /out/var/lib/tasguard

# ---- runtime: glibc + libgcc, no shell, uid/gid 65532 ----------------------------------
FROM gcr.io/distroless/cc-debian12:nonroot
COPY --from=builder /out/usr/local/bin/tasguard /usr/local/bin/tasguard
# The data dir must exist owned by the daemon's user, or a fresh named volume is root-owned.
COPY --from=builder --chown=65532:65532 /out/var/lib/tasguard /var/lib/tasguard
ENV TASGUARD_LISTEN=0.0.0.0:50051 \
    TASGUARD_METRICS_LISTEN=0.0.0.0:9090 \
    TASGUARD_DATA_DIR=/var/lib/tasguard \
    TASGUARD_LOG_FORMAT=json
USER 65532:65532
WORKDIR /var/lib/tasguard
# obstacles.json and audit.jsonl: the daemon's state. One container per volume.
VOLUME /var/lib/tasguard
# 50051 gRPC (health: grpc.health.v1.Health), 9090 Prometheus /metrics.
EXPOSE 50051 9090
STOPSIGNAL SIGTERM
ENTRYPOINT ["/usr/local/bin/tasguard", "serve"]
LABEL org.opencontainers.image.title="tasguard" \
      org.opencontainers.image.description="Networked collision guard for neutron triple-axis spectrometers" \
      org.opencontainers.image.licenses="Apache-2.0"

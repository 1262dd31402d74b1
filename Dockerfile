# syntax=docker/dockerfile:1
# Meniscus simulation service: `docker build -t meniscus . && docker run -p 8080:8080 -v meniscus-data:/data meniscus`

ARG RUST_IMAGE=rust:1.95-slim-bookworm

# 1. cargo-chef: a recipe of the dependencies, so that they are cached apart from the sources.
FROM ${RUST_IMAGE} AS chef
RUN cargo install cargo-chef --locked --version 0.1.78
WORKDIR /src

FROM chef AS planner
COPY . .
RUN cargo chef prepare --recipe-path recipe.json

# 2. Build the dependencies, then the binary.
FROM chef AS builder
ENV CARGO_PROFILE_RELEASE_DEBUG=0
COPY --from=planner /src/recipe.json recipe.json
RUN cargo chef cook --release --locked --recipe-path recipe.json
COPY . .
RUN cargo build --release --locked --bin meniscus \
    && strip target/release/meniscus \
    && mkdir -p /out/data \
    && cp target/release/meniscus /out/meniscus

# 3. Runtime: Debian slim, a numeric non-root user, data in a volume.
FROM debian:bookworm-slim AS runtime
COPY --from=builder /out/meniscus /usr/local/bin/meniscus
COPY --from=builder --chown=10001:10001 /out/data /data
USER 10001:10001
WORKDIR /data
ENV MENISCUS_DATA_DIR=/data
VOLUME ["/data"]
EXPOSE 8080
STOPSIGNAL SIGTERM
ENTRYPOINT ["/usr/local/bin/meniscus"]
CMD ["serve", "--addr", "0.0.0.0:8080", "--data-dir", "/data"]

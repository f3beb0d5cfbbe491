# SPDX-License-Identifier: MIT
# The bluenoise batch service image. Build from the repository root:
#   docker build -f docker/Dockerfile -t bluenoise .
#   podman build --format docker -f docker/Dockerfile -t bluenoise .   (docker format keeps
#                                                                       the HEALTHCHECK)
#   docker run -v spool:/spool bluenoise
# scripts/container-test.sh builds it with podman and checks the running container.

FROM debian:bookworm AS build
# Only what compiling the binary needs (no test, benchmark or formatting tools), first, so that
# source edits do not reinstall the toolchain.
COPY docker/build-packages.txt /tmp/build-packages.txt
RUN apt-get update \
 && sed -e 's/#.*//' -e 's/[[:space:]]//g' -e '/^$/d' /tmp/build-packages.txt \
    | DEBIAN_FRONTEND=noninteractive xargs apt-get install -y --no-install-recommends \
 && apt-get clean && rm -rf /var/lib/apt/lists/*
COPY . /src
RUN cmake -S /src -B /build -G Ninja -DCMAKE_BUILD_TYPE=Release -DBLUENOISE_BUILD_TESTS=OFF \
      -DBLUENOISE_BUILD_BENCH=OFF >/dev/null \
 && cmake --build /build -j "$(nproc)" --target bluenoise \
 && install -D --strip -m 0755 /build/service/bluenoise /out/bluenoise \
 && /out/bluenoise --version

FROM debian:bookworm-slim
# Only the shared libraries the binary links, and tini.
COPY docker/runtime-packages.txt /tmp/runtime-packages.txt
RUN apt-get update \
 && sed -e 's/#.*//' -e 's/[[:space:]]//g' -e '/^$/d' /tmp/runtime-packages.txt \
    | DEBIAN_FRONTEND=noninteractive xargs apt-get install -y --no-install-recommends \
 && apt-get clean \
 && rm -rf /var/lib/apt/lists/* /tmp/runtime-packages.txt
# A fixed UID/GID so that volume permissions can be set on the host (a regular, not a --system
# account: 10001 is above SYS_UID_MAX; --no-log-init: no sparse lastlog entry for it). /spool
# (with the input and output roots of CMD) is created here, owned by that user, so that a new
# named volume starts with this owner and these folders (the engine copies them into it).
RUN groupadd --gid 10001 bluenoise \
 && useradd --uid 10001 --gid 10001 --no-create-home --home-dir /nonexistent \
    --shell /usr/sbin/nologin --no-log-init bluenoise \
 && install -d -o 10001 -g 10001 -m 0750 /spool /spool/inputs /spool/outputs
COPY --from=build /out/bluenoise /usr/local/bin/bluenoise

# One volume for the whole spool, inputs and outputs included: the claim and commit protocol
# renames files between its folders, and rename(2) does not cross mounts.
VOLUME /spool
WORKDIR /spool
USER 10001:10001
# The service drains on SIGTERM within drain_timeout_s (8 s), below docker stop's 10 s grace.
STOPSIGNAL SIGTERM
HEALTHCHECK --interval=30s --timeout=5s --start-period=10s --retries=3 CMD ["/usr/local/bin/bluenoise", "healthcheck", "--spool", "/spool"]
# tini as PID 1 forwards SIGTERM to the service, reaps zombies and passes on its exit code.
ENTRYPOINT ["/usr/bin/tini", "--", "/usr/local/bin/bluenoise"]
CMD ["serve", "--spool", "/spool", "--input-root", "/spool/inputs", "--output-root", "/spool/outputs"]

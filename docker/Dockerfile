# SPDX-License-Identifier: MIT
# The bluenoise batch service image. Build from the repository root:
#   docker build -f docker/Dockerfile -t bluenoise .
#   docker run -v spool:/spool bluenoise
# scripts/container-test.sh replays the final stage in a debootstrap chroot (no engine needed):
# it runs this file's RUN lines, so keep each instruction of the final stage on lines the
# script can read (RUN, COPY, USER, WORKDIR; JSON arrays for ENTRYPOINT/CMD/HEALTHCHECK).

FROM debian:bookworm AS build
# The dependency layer first, so that source edits do not reinstall the toolchain.
COPY scripts/install-deps.sh scripts/build-packages.txt /src/scripts/
RUN bash /src/scripts/install-deps.sh && rm -rf /var/lib/apt/lists/*
COPY . /src
WORKDIR /src
RUN BUILD_DIR=/build bash scripts/build.sh -DBLUENOISE_BUILD_TESTS=OFF -DBLUENOISE_BUILD_BENCH=OFF \
 && install -D --strip -m 0755 /build/service/bluenoise /out/bluenoise \
 && /out/bluenoise --version

FROM debian:bookworm-slim
# Only the shared libraries the binary links, from one list the engine-less test also installs.
COPY docker/runtime-packages.txt /tmp/runtime-packages.txt
RUN apt-get update \
 && sed -e 's/#.*//' -e 's/[[:space:]]//g' -e '/^$/d' /tmp/runtime-packages.txt \
    | DEBIAN_FRONTEND=noninteractive xargs apt-get install -y --no-install-recommends \
 && rm -rf /var/lib/apt/lists/* /tmp/runtime-packages.txt
# A fixed UID/GID so that volume permissions can be set on the host. /spool (with the input and
# output roots of CMD) is created here, owned by that user, so that a new named volume starts
# with this owner and these folders (Docker copies them into it).
RUN groupadd --system --gid 10001 bluenoise \
 && useradd --system --uid 10001 --gid 10001 --no-create-home --home-dir /nonexistent \
    --shell /usr/sbin/nologin bluenoise \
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

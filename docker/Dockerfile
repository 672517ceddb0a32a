# showroomd, showroom-batch and showroom-render in a container, rendering on the CPU through
# lavapipe (or on a GPU whose Vulkan ICD the container runtime mounts). From the repository root:
#   docker build -f docker/Dockerfile -t showroom .          (or podman build)
#   docker run --rm -p 8080:8080 showroom
#   docker run --rm -v "$PWD/ci:/work" showroom showroom-batch /work/manifest.json --out /work/out --golden /work/golden
# Two stages: the build stage has the compiler and the -dev packages; the runtime stage has only
# the programs and the libraries they load (scripts/install-deps.sh --runtime), as a non-root user.

FROM debian:12 AS build
WORKDIR /src
# The package list first, so that a source change does not reinstall the toolchain.
COPY scripts/install-deps.sh scripts/
RUN scripts/install-deps.sh && rm -rf /var/lib/apt/lists/*
COPY . .
RUN cmake -S . -B /build -G Ninja -DCMAKE_BUILD_TYPE=Release -DBUILD_TESTING=OFF \
 && cmake --build /build --parallel "$(nproc)" --target showroomd showroom-batch showroom-render \
 && install -D -s -m 0755 -t /out/usr/local/bin /build/bin/showroomd /build/bin/showroom-batch /build/bin/showroom-render

FROM debian:12-slim AS runtime
COPY scripts/install-deps.sh /tmp/install-deps.sh
RUN /tmp/install-deps.sh --runtime \
 && rm -rf /var/lib/apt/lists/* /tmp/install-deps.sh \
 && useradd --uid 10001 --shell /usr/sbin/nologin --user-group --home-dir /var/lib/showroom --create-home showroom
COPY --from=build /out/ /
USER showroom
WORKDIR /var/lib/showroom
# The caches (showroomd's pipelines, Mesa's shaders) under /tmp: a read-only root with a tmpfs
# there (docker run --read-only --tmpfs /tmp, or Kubernetes' emptyDir) keeps them for the
# container's life instead of compiling every pipeline at each frame's first use.
ENV XDG_CACHE_HOME=/tmp/cache
EXPOSE 8080
HEALTHCHECK --interval=30s --timeout=5s --start-period=30s --retries=3 \
  CMD curl -fsS -o /dev/null http://127.0.0.1:8080/healthz || exit 1
# SIGTERM drains: the daemon answers what it has started, then exits.
STOPSIGNAL SIGTERM
CMD ["showroomd", "--host", "0.0.0.0", "--port", "8080"]

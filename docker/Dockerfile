# showroomd in a container, CPU rendering through lavapipe. Build from the repository root:
#   docker build -f docker/Dockerfile -t showroomd .
FROM debian:12
COPY . /src
WORKDIR /src
RUN scripts/build.sh && rm -rf /var/lib/apt/lists/*
EXPOSE 8080
CMD ["build/bin/showroomd", "--host", "0.0.0.0", "--port", "8080"]

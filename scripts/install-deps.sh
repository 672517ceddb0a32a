#!/usr/bin/env bash
# The one list of Debian 12 packages Showroom needs: used by the README, by .ci/run and by docker/.
#   install-deps.sh          what building and running showroomd needs
#   install-deps.sh --test   and what the tests need besides (chromium and Node.js for the browser test,
#                            kubectl for the deploy/kubernetes check, nginx for the local cluster's,
#                            clang 16 with libFuzzer and the sanitizer runtimes for scripts/fuzz.sh)
#   install-deps.sh --fuzz   what building showroomd needs, and clang 16 with libFuzzer
#   install-deps.sh --runtime  only what the built programs load (docker/Dockerfile's runtime stage):
#                            no compiler, no -dev package
#   install-deps.sh MODE --list  prints that list instead of installing it
set -euo pipefail
if [ "${1:-}" = "--runtime" ]; then
  # The libraries showroomd, showroom-batch and showroom-render link (objdump -p: NEEDED), lavapipe,
  # and curl for the container's HEALTHCHECK.
  # No OpenImageIO: none of them links it (its dependencies were some 460 MiB of the image).
  PACKAGES=(libvulkan1 mesa-vulkan-drivers libopenexr-3-1-30 libpng16-16 libstb0 libembree3-3 libprometheus-cpp-core1.0 libzip4
            libtinygltf2d libdeflate0 libturbojpeg0 libwebp7 curl)
else
PACKAGES=(
  build-essential cmake ninja-build pkg-config
  libvulkan-dev mesa-vulkan-drivers vulkan-validationlayers vulkan-tools
  glslang-tools
  libglm-dev libtinygltf-dev nlohmann-json3-dev libstb-dev
  libopenimageio-dev openimageio-tools libopenexr-dev
  libdeflate-dev libturbojpeg0-dev libwebp-dev libpng-dev
  libboost1.81-dev
  libzip-dev
  libembree-dev
  prometheus-cpp-dev
  libgtest-dev
  curl
)
fi
if [ "${1:-}" = "--test" ] || [ "${1:-}" = "--fuzz" ]; then
  PACKAGES+=(clang-16 llvm-16 libfuzzer-16-dev libclang-rt-16-dev)
fi
if [ "${1:-}" = "--test" ]; then
  # nginx: the balancer of the local cluster's test (scripts/cluster.sh, Deploy.LocalCluster).
  PACKAGES+=(chromium nginx)
  # Node.js and npm: Debian's packages, unless the machine already has node and npm (a
  # nodesource nodejs bundles npm and conflicts with Debian's npm package).
  command -v node >/dev/null || PACKAGES+=(nodejs)
  command -v npm >/dev/null || PACKAGES+=(npm)
  # kubectl, for `kubectl kustomize deploy/kubernetes` in the tests: Debian's, unless the machine
  # has one (another package's kubectl would conflict with it).
  command -v kubectl >/dev/null || PACKAGES+=(kubernetes-client)
fi
if [ "${2:-}" = "--list" ]; then
  printf '%s\n' "${PACKAGES[@]}"
  exit 0
fi
missing=()
for p in "${PACKAGES[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all ${#PACKAGES[@]} packages present"
  exit 0
fi
SUDO=""
[ "$(id -u)" -eq 0 ] || SUDO="sudo"
echo "install-deps: installing ${missing[*]}"
$SUDO apt-get update -qq
DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"

find_package(GTest REQUIRED)
include(GoogleTest)

function(showroom_test name)
  add_executable(${name} ${ARGN})
  target_link_libraries(${name} PRIVATE GTest::gtest_main ${SHOWROOM_TEST_LIBS})
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  # Two test processes at a time (scripts/test.sh) share lavapipe's cores; each gets a generous timeout.
  # The pipeline cache file every test process reads at start and writes back (vk/context.h).
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300
                       ENVIRONMENT SHOWROOM_PIPELINE_CACHE=${CMAKE_BINARY_DIR}/pipeline-cache.bin)
endfunction()

set(SHOWROOM_TEST_LIBS showroom_protocol)
showroom_test(test_protocol test_protocol.cpp)
target_compile_definitions(test_protocol PRIVATE README_PATH="${CMAKE_SOURCE_DIR}/README.md" DOCS_DIR="${CMAKE_SOURCE_DIR}/docs")

set(SHOWROOM_TEST_LIBS showroom_parsers)
showroom_test(test_parsers test_parsers.cpp)

set(SHOWROOM_TEST_LIBS showroom_renderer PkgConfig::OIIO PkgConfig::WEBP)
showroom_test(test_encode test_encode.cpp)

set(SHOWROOM_TEST_LIBS showroom_scene showroom_protocol)
showroom_test(test_gltf_import test_gltf_import.cpp)

target_link_libraries(test_gltf_import PRIVATE PkgConfig::OIIO)
set(SHOWROOM_TEST_LIBS showroom_frame_graph)
showroom_test(test_frame_graph test_frame_graph.cpp)
set(SHOWROOM_TEST_LIBS showroom_renderer showroom_protocol)
showroom_test(test_render test_render.cpp)
showroom_test(test_aovs test_aovs.cpp)
showroom_test(test_effects test_effects.cpp)
showroom_test(test_ao test_ao.cpp)
showroom_test(test_shadows test_shadows.cpp)
showroom_test(test_aa test_aa.cpp)
showroom_test(test_bloom test_bloom.cpp)
showroom_test(test_glow test_glow.cpp)
showroom_test(test_floor_reflection test_floor_reflection.cpp)
showroom_test(test_probes test_probes.cpp)
showroom_test(test_sss test_sss.cpp)
showroom_test(test_ibl test_ibl.cpp)
target_link_libraries(test_ibl PRIVATE PkgConfig::OIIO)
target_compile_definitions(test_ibl PRIVATE CARPAINT_SCHEMA="${CMAKE_SOURCE_DIR}/docs/carpaint.schema.json")
showroom_test(test_reference test_reference.cpp)
showroom_test(test_pathtrace test_pathtrace.cpp)
showroom_test(test_graph_gpu test_graph_gpu.cpp)

set(SHOWROOM_TEST_LIBS showroom_vk)
showroom_test(test_shared_layout test_shared_layout.cpp)
target_compile_definitions(test_shared_layout PRIVATE
  GLSLANG="${GLSLANG_VALIDATOR}" SHADER_INCLUDE_DIR="${CMAKE_SOURCE_DIR}/shaders/include"
  LAYOUT_PROBE="${CMAKE_CURRENT_SOURCE_DIR}/layout_probe.frag")

set(SHOWROOM_TEST_LIBS showroom_server showroom_client PkgConfig::LIBZIP PkgConfig::OIIO)
showroom_test(test_http test_http.cpp)
target_compile_definitions(test_http PRIVATE SHOWROOMD_PATH="$<TARGET_FILE:showroomd>"
                                             SHOWROOM_RENDER_PATH="$<TARGET_FILE:showroom-render>")
add_dependencies(test_http showroomd showroom-render)

set(SHOWROOM_TEST_LIBS showroom_client showroom_protocol PkgConfig::OIIO Boost::headers)
showroom_test(test_stream test_stream.cpp)
target_compile_definitions(test_stream PRIVATE SHOWROOMD_PATH="$<TARGET_FILE:showroomd>")
add_dependencies(test_stream showroomd)

# The browser configurator in Debian's chromium, driven by playwright-core (npm ci in scripts/test.sh).
# Without node the test is still registered, and fails.
find_program(NODE node)
if(NOT NODE)
  set(NODE node)
endif()
add_test(NAME Browser.Configurator
         COMMAND ${NODE} ${CMAKE_CURRENT_SOURCE_DIR}/browser/configurator.test.mjs $<TARGET_FILE:showroomd>)
# Alone: its checks race a stream's frames against picks, and lost once in eight runs beside another test.
set_tests_properties(Browser.Configurator PROPERTIES TIMEOUT 300 RUN_SERIAL TRUE)

set(SHOWROOM_TEST_LIBS showroom_server showroom_client PkgConfig::LIBZIP)
showroom_test(test_reliability test_reliability.cpp)
target_compile_definitions(test_reliability PRIVATE SHOWROOMD_PATH="$<TARGET_FILE:showroomd>")
add_dependencies(test_reliability showroomd)

set(SHOWROOM_TEST_LIBS showroom_client Boost::headers)
showroom_test(test_security test_security.cpp)
target_compile_definitions(test_security PRIVATE SHOWROOMD_PATH="$<TARGET_FILE:showroomd>")
add_dependencies(test_security showroomd)

# showroom-ladder writes the JSON, the chart, a heat map per rung and the page that shows them,
# and reports each step on stderr as it is measured (the reference first, the last rung last);
# against the path tracer (ao's default truth) the truth comes first and ao's own reference is a rung.
add_test(NAME Ladder.CliWritesJsonChartHeatMapsAndPage
         COMMAND bash -c "set -e; d=$(mktemp -d); $<TARGET_FILE:showroom-ladder> --width 32 --height 32 --frames 1 --ao_rays 8 --truth model --out $d 2>$d/log; \
grep -q '\"rung\": \"hbao-2x8-half\"' $d/ladder.json; grep -Eq '^  \\[1/[0-9]+\\] reference ' $d/log; \
grep -Eq '^  \\[([0-9]+)/\\1\\] traced-16-half .* ms .*rmse' $d/log; grep -q '<svg' $d/ladder.svg; test -s $d/error-ssao.png; \
test -s $d/error-hbao-8.png; grep -q 'ladder.svg' $d/index.html; ! $<TARGET_FILE:showroom-ladder> --effect bogus --out $d 2>/dev/null; \
$<TARGET_FILE:showroom-ladder> --width 32 --height 32 --frames 1 --ao_rays 8 --trace_samples 4 --out $d 2>$d/log; \
grep -Eq '^  \\[1/12\\] pathtrace:path ' $d/log; grep -Eq '^  \\[12/12\\] reference .* ms .*rmse' $d/log; \
grep -q '\"truth\": \"path\"' $d/ladder.json; grep -q 'truth: path' $d/index.html; rm -rf $d")
set_tests_properties(Ladder.CliWritesJsonChartHeatMapsAndPage PROPERTIES TIMEOUT 300)

# showroom-batch: its manifest checks in-process, and the tool itself run as CI would run it.
set(SHOWROOM_TEST_LIBS showroom_batch_manifest showroom_protocol showroom_scene PkgConfig::OIIO)
showroom_test(test_batch test_batch.cpp)
target_compile_definitions(test_batch PRIVATE SHOWROOM_BATCH_PATH="$<TARGET_FILE:showroom-batch>"
                                              SHOWROOMD_PATH="$<TARGET_FILE:showroomd>"
                                              MANIFEST_SCHEMA_PATH="${CMAKE_SOURCE_DIR}/clients/batch/manifest.schema.json")
target_link_libraries(test_batch PRIVATE showroom_client)
add_dependencies(test_batch showroom-batch showroomd)

# docker/Dockerfile's runtime stage against what the shipped programs link (no container engine needed).
add_test(NAME Deploy.RuntimeStageHasWhatTheProgramsLink
         COMMAND ${CMAKE_SOURCE_DIR}/tests/deploy/runtime_packages.sh $<TARGET_FILE:showroomd> $<TARGET_FILE:showroom-batch>
                 $<TARGET_FILE:showroom-render>)
# deploy/kubernetes rendered by kubectl kustomize, against the Kubernetes API schemas and the daemon
# (npm ci --prefix tests/deploy in scripts/test.sh; no cluster).
add_test(NAME Deploy.KubernetesKustomization
         COMMAND ${NODE} ${CMAKE_CURRENT_SOURCE_DIR}/deploy/kubernetes.test.mjs $<TARGET_FILE:showroomd>)
# deploy/local/nginx-conf.sh's configuration against the Ingresses of `kubectl kustomize`, and nginx -t.
add_test(NAME Deploy.NginxMatchesIngress COMMAND ${NODE} ${CMAKE_CURRENT_SOURCE_DIR}/deploy/nginx.test.mjs)
# scripts/cluster.sh 3 behind real nginx, with the page in chromium: affinity, a replica killed,
# a rolling restart. Alone: its 5 s reconnection bound is a latency, and it runs three daemons.
add_test(NAME Deploy.LocalCluster COMMAND ${NODE} ${CMAKE_CURRENT_SOURCE_DIR}/deploy/cluster.test.mjs $<TARGET_FILE:showroomd> $<TARGET_FILE:showroom-batch>)
set_tests_properties(Deploy.LocalCluster PROPERTIES TIMEOUT 450 RUN_SERIAL TRUE)

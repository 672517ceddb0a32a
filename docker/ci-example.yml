# A GitHub Actions workflow for a repository of 3D assets: on every change, render the views of
# renders.json in the Showroom image and fail when a picture differs from its golden.
# Copy it to .github/workflows/renders.yml there. It expects, in that repository:
#   renders.json     the jobs (Showroom's clients/batch/manifest.schema.json); scene paths relative to it
#   golden/          the approved images: run the same command with --update-golden and commit them
# and the image built from Showroom's docker/Dockerfile, pushed where the runner can pull it.
name: renders
on:
  push:
    paths: ["models/**", "renders.json", "golden/**"]
  pull_request:
    paths: ["models/**", "renders.json", "golden/**"]
env:
  SHOWROOM_IMAGE: ghcr.io/your-org/showroom:0.1.0
jobs:
  render:
    runs-on: ubuntu-latest
    timeout-minutes: 30
    steps:
      - uses: actions/checkout@v4
      - name: Render and compare with the goldens
        # The workspace is mounted at /work; the image's user is uid 10001, so run as the runner's
        # own user to write out/. Exit 1: a picture differs; 2: a job could not render.
        run: >-
          docker run --rm --user "$(id -u):$(id -g)" -e HOME=/tmp
          -v "$GITHUB_WORKSPACE:/work" -w /work "$SHOWROOM_IMAGE"
          showroom-batch renders.json --out out --golden golden
      - name: Keep the images, heat maps and reports
        if: always()
        uses: actions/upload-artifact@v4
        with:
          name: renders
          path: out/
      - name: Summarize the report
        if: always()
        run: |
          test -f out/report.json || exit 0
          jq -r '"| job | status | GPU ms | RMSE | SSIM |", "|---|---|---|---|---|",
                 (.jobs[] | "| \(.name) | \(.status) | \(.gpu_ms // "" | tostring | .[0:6]) | \(.compare.rmse // "") | \(.compare.ssim // "") |")' \
            out/report.json >> "$GITHUB_STEP_SUMMARY"

#!/usr/bin/env bash
# The README's contact sheet: each scene at each quality level, as the daemon renders it by
# default (no options but the size and the level), with the frame's GPU ms under each picture
# (the sum of Server-Timing's passes; quality=reference is the path tracer, whose CPU ms it is).
#
#   scripts/contact-sheet.sh OUT.png [SCENE.glb ...]
#
# The embedded default scene comes first, then each .glb given. Needs build/bin/showroomd, curl,
# jq, oiiotool (openimageio-tools) and a DejaVu font (fonts-dejavu-core). Prints a Markdown table
# of the same figures.
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:?usage: scripts/contact-sheet.sh OUT.png [SCENE.glb ...]}
shift
font=/usr/share/fonts/truetype/dejavu/DejaVuSansMono.ttf
[ -f "$font" ] || { echo "contact-sheet: $font is missing (apt-get install fonts-dejavu-core)" >&2; exit 1; }
W=${SHEET_WIDTH:-320} H=${SHEET_HEIGHT:-240} port=${SHEET_PORT:-18093}
levels=(off draft balanced high reference)
tmp=$(mktemp -d)
build/bin/showroomd --port "$port" --quiet >"$tmp/daemon.log" 2>&1 &
daemon=$!
trap 'kill $daemon 2>/dev/null; rm -rf "$tmp"' EXIT
for _ in $(seq 100); do curl -sf "http://127.0.0.1:$port/healthz" >/dev/null && break; sleep 0.1; done

names=(default) ids=("")
for f in "$@"; do
  case "$f" in
    *.glb) ;;
    *) echo "contact-sheet: $f: give a .glb (a .gltf with its files goes up as multipart or a zip: docs/usage.md)" >&2; exit 1 ;;
  esac
  names+=("$(basename "${f%.*}")")
  id=$(curl -s -H 'Content-Type: model/gltf-binary' --data-binary @"$f" "http://127.0.0.1:$port/v1/scenes" | jq -r '.id // empty')
  [ -n "$id" ] || { echo "contact-sheet: the daemon refused $f" >&2; exit 1; }
  ids+=("$id")
done

tiles=()
echo "| scene | $(IFS='|'; echo "${levels[*]}" | sed 's/|/ | /g') |"
echo "|---|$(printf -- '---|%.0s' "${levels[@]}")"
for i in "${!names[@]}"; do
  row="| ${names[$i]} |"
  for level in "${levels[@]}"; do
    q="width=$W&height=$H&quality=$level"
    [ -n "${ids[$i]}" ] && q="$q&scene=${ids[$i]}"
    img="$tmp/$i-$level.png"
    # A warm frame: the first of a scene state also bakes and captures what later frames keep.
    curl -sf -o /dev/null "http://127.0.0.1:$port/v1/render?$q"
    timing=$(curl -sf -D - -o "$img" "http://127.0.0.1:$port/v1/render?$q" | tr -d '\r' | grep -i '^server-timing:' | cut -d' ' -f2-)
    ms=$(echo "$timing" | tr ',' '\n' | grep -v '^ *queue;' | sed -n 's/.*dur=\([0-9.]*\).*/\1/p' | awk '{s += $1} END {printf "%.0f", s}')
    oiiotool --create "${W}x28" 3 --fill:color=1,1,1 "0,0,${W},28" \
      --text:x=6:y=20:size=14:color=0.1,0.1,0.1:font="$font" "${names[$i]} $level: $ms ms" -o "$tmp/$i-$level-label.png"
    # The picture on a canvas with the label under it (--paste: the image below the stack's top onto the top).
    oiiotool "$img" --ch R,G,B --create "${W}x$((H + 28))" 3 --paste +0+0 "$tmp/$i-$level-label.png" --swap --paste "+0+$H" \
      -o "$tmp/$i-$level-tile.png"
    tiles+=("$tmp/$i-$level-tile.png")
    row="$row $ms ms |"
  done
  echo "$row"
done
oiiotool "${tiles[@]}" --mosaic:pad=4 "${#levels[@]}x${#names[@]}" -o "$out"
echo "contact-sheet: wrote $out (${#names[@]} scenes x ${#levels[@]} levels, ${W}x${H})" >&2

#!/bin/bash
# Measures commits side by side, within minutes of each other, on the same inputs: the series
# table of benches/NOTES.md. Needs ffmpeg; builds each commit in a scratch worktree.
#
#     benches/series.sh COMMIT...        (e.g. benches/series.sh bba2630 dd69ee6)
#
# For each commit: `defish bench --sizes 2048` (the still and stream rows), 60 frames of 1920²
# rgb24 through a pipe three times, ffmpeg v360 on the same pipe once, and one 4096² RGB PNG
# corrected twice. Times are wall-clock seconds from /usr/bin/time.
set -euo pipefail
repo=$(git -C "$(dirname "$0")" rev-parse --show-toplevel)
work=${SERIES_DIR:-/tmp/defish-series}
mkdir -p "$work"
tree=$work/tree
target=$work/target
[ -d "$tree" ] || git -C "$repo" worktree add -q --detach "$tree" HEAD

# The inputs, made once with the current checkout's defish.
cargo build --release -q --manifest-path "$repo/Cargo.toml"
now=$repo/target/release/defish
if [ ! -f "$work/f1920.raw" ]; then
  "$now" synth "$work/f1920.png" --canvas 1920x1920 --circle 960,960,960
  ffmpeg -v error -loop 1 -i "$work/f1920.png" -frames:v 60 -f rawvideo -pix_fmt rgb24 "$work/f1920.raw"
fi
[ -f "$work/in4096.png" ] || "$now" synth "$work/in4096.png" --canvas 4096x4096 --circle 2048,2048,2048

v360="v360=input=fisheye:output=equirect:ih_fov=180:iv_fov=180:h_fov=180:v_fov=180:interp=linear:w=1920:h=1920"
cd "$work"
for c in "$@"; do
  git -C "$tree" checkout -q --detach "$c"
  CARGO_TARGET_DIR=$target cargo build --release -q --manifest-path "$tree/Cargo.toml"
  d=$target/release/defish
  echo "== $c"
  "$d" bench --sizes 2048 2>/dev/null | grep -E "^(still|stream) "
  for _ in 1 2 3; do
    /usr/bin/time -f "pipe %e" sh -c "cat f1920.raw | $d stream --size 1920x1920 --pix-fmt rgb24 --circle 960,960,960 > /dev/null"
  done
  /usr/bin/time -f "ffmpeg-pipe %e" sh -c \
    "cat f1920.raw | ffmpeg -v error -f rawvideo -pix_fmt rgb24 -s 1920x1920 -i - -vf $v360 -f rawvideo - > /dev/null"
  for _ in 1 2; do
    /usr/bin/time -f "still4096 %e" "$d" correct in4096.png -o out4096.png --circle 2048,2048,2048 --size 4096x4096
  done
done

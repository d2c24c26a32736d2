#!/usr/bin/env bash
# The whole job of correcting a clip, side by side: `defish video` against ffmpeg's own v360
# with the same encoder settings, and the three-process pipe `ffmpeg | defish stream | ffmpeg`,
# on one synthetic 1280² clip of 120 frames (a 190° lens) into its 360° x 180°-shaped latlong.
# Each is run RUNS times in turn; the wall times are printed, and the ratios to ffmpeg's.
# `defish video` needs ffprobe beside ffmpeg; where there is none (a static ffmpeg alone) it is
# left out and said so.
#
#   benches/video_vs_ffmpeg.sh [DEFISH] [RUNS]
set -euo pipefail
DEFISH=$(realpath "${1:-target/release/defish}")
RUNS=${2:-2}
D=$(mktemp -d)
trap 'rm -rf "$D"' EXIT
"$DEFISH" synth "$D/in.png" --canvas 1280x1280 --circle 640,640,640 --fov 190
ffmpeg -v error -y -loop 1 -i "$D/in.png" -f lavfi -i "sine=frequency=440:duration=5" -t 5 -r 24 \
    -c:v libx264 -crf 12 -pix_fmt yuv420p -c:a aac -shortest "$D/clip.mp4"
ENC=(-c:v libx264 -crf 18 -pix_fmt yuv420p)
t() { local s e; s=$(date +%s.%N); "$@" >/dev/null 2>&1; e=$(date +%s.%N); awk -v s="$s" -v e="$e" 'BEGIN { printf "%.3f", e - s }'; }
ratio() { awk -v a="$1" -v b="$2" 'BEGIN { printf "%.2f", a / b }'; }
for run in $(seq "$RUNS"); do
    ff=$(t ffmpeg -v error -y -i "$D/clip.mp4" -vf "v360=fisheye:e:ih_fov=190:iv_fov=190:h_fov=190:v_fov=180:w=1352:h=1280" "${ENC[@]}" -c:a copy "$D/ff.mp4")
    if command -v ffprobe >/dev/null; then
        dv=$(t "$DEFISH" video "$D/clip.mp4" -o "$D/defish.mp4" --circle 640,640,640 --fov 190 --size 1352x1280)
        video="defish video $dv s ($(ratio "$ff" "$dv")x ffmpeg's speed)"
    else
        video="defish video not run (no ffprobe on PATH)"
    fi
    pipe=$(t sh -c "ffmpeg -v error -i '$D/clip.mp4' -f yuv4mpegpipe - | '$DEFISH' stream --format y4m --circle 640,640,640 --fov 190 --out-size 1352x1280 | ffmpeg -v error -y -f yuv4mpegpipe -i - ${ENC[*]} '$D/pipe.mp4'")
    echo "run $run: ffmpeg v360 $ff s, $video, pipe $pipe s ($(ratio "$ff" "$pipe")x)"
done
# Frames in each output, as the decoder counts them.
frames() { ffmpeg -v error -i "$1" -map 0:v:0 -f null - -stats 2>&1 | tr '\r' '\n' | sed -n 's/^frame= *\([0-9]*\).*/\1/p' | tail -1; }
echo "frames: $([ -f "$D/defish.mp4" ] && frames "$D/defish.mp4" || echo -) (defish video), $(frames "$D/pipe.mp4") (pipe), $(frames "$D/ff.mp4") (ffmpeg)"

#!/usr/bin/env bash
# Record the shipped teaching session bags/teaching_session: the live graph (kroco launch:
# simulated driver with its scripted teacher, segmenter, classifier) demonstrating each
# of the eight skills once, recorded by `kroco bag record` (MCAP, zstd chunks).
# Usage: scripts/record_sample_bag.sh [OUT]   (default bags/teaching_session)
set -euo pipefail
cd "$(dirname "$0")/.."
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
export ROS_DOMAIN_ID="${ROS_DOMAIN_ID:-57}"
OUT="${1:-bags/teaching_session}"
RATE="${KROCO_SAMPLE_RATE:-200}"
SEED="${KROCO_SAMPLE_SEED:-1}"
# The model the classifier labels with is shipped beside the bag, so the recorded live
# labels can be checked against `kroco label --model` even after the default model changes.
MODEL="${KROCO_SAMPLE_MODEL:-src/kroco_ros/data/default_model.npz}"
SKILLS=(touch press press_and_slide contour insert hand_over turn push)
KROCO=.venv/bin/kroco
if [ -e "$OUT" ]; then echo "$OUT exists; remove it first" >&2; exit 2; fi
mkdir -p "$(dirname "$OUT")"

PARAMS="$(mktemp --suffix=.yaml)"
LOG="$(mktemp --suffix=.log)"
# The classifier's corrections store and retrained model of this recording only: with the
# user's own store ($XDG_DATA_HOME/kroco_ros) it would retrain on whatever corrections are
# there, and the recorded labels would not be the shipped model's.
export XDG_DATA_HOME="$(mktemp -d)"
trap 'rm -f "$PARAMS"; rm -rf "$XDG_DATA_HOME"; [ -n "${LAUNCH:-}" ] && kill -INT "$LAUNCH" 2>/dev/null; wait' EXIT
# The shipped parameters, with the driver demonstrating the sequence once.
sed -e 's/^\(\s*repeat:\).*/\1 false/' config/kroco.yaml > "$PARAMS"

# Recorder first, so it is there from the first sample; it stops by itself 3 s after
# the eighth annotation, when the last window has been cut and labelled.
# --duration: a safety stop should the session never finish.
$KROCO bag record "$OUT" --stop-after annotations "${#SKILLS[@]}" --linger 3 --duration 900 &
REC=$!
sleep 2
$KROCO launch --params-file "$PARAMS" --skills "${SKILLS[@]}" --rate "$RATE" --seed "$SEED" \
    --model "$MODEL" \
    > "$LOG" 2>&1 &
LAUNCH=$!
wait "$REC"
kill -INT "$LAUNCH"; wait "$LAUNCH" || true
LAUNCH=
cp "$MODEL" "${OUT}_model.npz"
grep -E 'annotation|window [0-9]+: [a-z_]+ \(' "$LOG" | tail -n 40 || true
echo "graph log: $LOG"
$KROCO bag info "$OUT"

#!/usr/bin/env bash
# Regenerates the README's Results and Performance numbers from a built tree:
#   ./scripts/build.sh && ./scripts/results.sh [DATA_DIR]   (DATA_DIR default ../shared/data)
# Prints markdown: the dev-set table (per sequence and summed over all scans, both
# protocols, methods local / paper / ransac), the simulated scenes, and the speed rows
# (the RESULT line of hfsd_bench).
set -uo pipefail
export PATH=/usr/bin:/bin:$PATH
cd "$(dirname "$0")/.."
B=${B:-devel/lib/hfsd}
DATA=${1:-../shared/data}
SEQUENCES=${SEQUENCES:-00,02,03,04,06}
row() { echo "| \`$*\` | $("$@" 2>/dev/null | tail -n 1 | sed 's/^RESULT //') |"; }

# One table row of the dev set: ground IoU per sequence (SEQ rows of hfsd_eval), then the
# summed TOTAL's IoU, precision and recall.
devrow() {
  local method=$1 proto=$2
  shift 2
  local out
  out=$("$B/hfsd_eval" --root "$DATA/semantickitti" --sequence "$SEQUENCES" --protocol "$proto" --method "$method" "$@" 2>/dev/null)
  local seqs total
  seqs=$(echo "$out" | awk '$1 == "SEQ" { printf " %s |", $10 }')
  total=$(echo "$out" | awk '$1 == "TOTAL" { printf " **%s** | %s | %s |", $9, $10, $11 }')
  local label="$method"
  [[ $# -gt 0 ]] && label="$method $*"
  echo "| $label | $proto |$seqs$total"
}

if [[ -d $DATA/semantickitti ]]; then
  IFS=, read -ra S <<< "$SEQUENCES"
  echo "## Dev set (hfsd_eval --sequence $SEQUENCES; ground IoU %, summed over the points of each sequence's scans; TOTAL summed over all scans)"
  header="| method | protocol |"
  rule="|---|---|"
  for s in "${S[@]}"; do header+=" $s |"; rule+="---|"; done
  echo "$header TOTAL IoU | precision | recall |"
  echo "$rule---|---|---|"
  for proto in benchmark hfsd; do
    devrow local $proto
    devrow paper $proto
    devrow paper $proto --param row_source=inclination
    devrow ransac $proto
  done
  echo
fi

echo "## Simulated scenes (hfsd_eval --sim, os0-128, 2 frames)"
echo "| command | RESULT |"
echo "|---|---|"
for proto in benchmark hfsd; do
  for scene in hall yard; do
    for m in local paper ransac; do
      row $B/hfsd_eval --sim $scene --sensor os0-128 --frames 2 --protocol $proto --method $m
    done
  done
done

echo
echo "## Speed (hfsd_bench, one thread, median over repeats)"
echo "| command | RESULT |"
echo "|---|---|"
if [[ -d $DATA/semantickitti ]]; then
  KITTI="--root $DATA/semantickitti --sequence 00"
  row $B/hfsd_bench $KITTI --first 0 --last 5 --method local
  row $B/hfsd_bench $KITTI --first 0 --last 5 --method paper
fi
row $B/hfsd_bench --sim hall --sensor os0-128 --method local
row $B/hfsd_bench --sim hall --sensor os0-128 --method paper

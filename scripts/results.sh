#!/usr/bin/env bash
# Regenerates the README's Results and Performance numbers from a built tree:
#   ./scripts/build.sh && ./scripts/results.sh [DATA_DIR]   (DATA_DIR default ../shared/data)
# Prints one table row per run: the RESULT line of hfsd_eval / hfsd_bench.
set -uo pipefail
export PATH=/usr/bin:/bin:$PATH
cd "$(dirname "$0")/.."
B=build/devel/lib/hfsd
DATA=${1:-../shared/data}
KITTI="--root $DATA/semantickitti --sequence 00"
row() { echo "| \`$*\` | $("$@" 2>/dev/null | tail -n 1 | sed 's/^RESULT //') |"; }

echo "## Accuracy (hfsd_eval; summed over all points of all scans)"
echo "| command | RESULT |"
echo "|---|---|"
for proto in benchmark hfsd; do
  if [[ -d $DATA/semantickitti ]]; then
    row $B/hfsd_eval $KITTI --first 0 --last 2 --protocol $proto --method local
    row $B/hfsd_eval $KITTI --first 0 --last 2 --protocol $proto --method paper --param row_source=inclination
    row $B/hfsd_eval $KITTI --first 0 --last 2 --protocol $proto --method paper
    row $B/hfsd_eval $KITTI --first 0 --last 2 --protocol $proto --method ransac
  fi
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
  row $B/hfsd_bench $KITTI --first 0 --last 5 --method local
  row $B/hfsd_bench $KITTI --first 0 --last 5 --method paper
fi
row $B/hfsd_bench --sim hall --sensor os0-128 --method local
row $B/hfsd_bench --sim hall --sensor os0-128 --method paper

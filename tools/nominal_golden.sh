#!/usr/bin/env bash
# Rewrite one reference of tests/cli/nominal_golden.json: the nominal runs of
# tests/cli/nominal_golden_test.py as computed by the ptsim of COMMIT, built in a scratch worktree
# (Release, ccache if installed). The other reference is kept.
#
#   bash tools/nominal_golden.sh REFERENCE [COMMIT] [WORKTREE]
#
#   REFERENCE  pinned (what the bitwise tier compares with; rewrite it from the engine that has
#              an intended change of the nominal runs, once the accuracy tier passes) or
#              pre_physical (the accuracy tier's)
#   COMMIT     default HEAD for pinned, 1e79491 (b082e9b^, before the physical-time phase) for
#              pre_physical
#   WORKTREE   default ${TMPDIR:-/tmp}/ptsim_golden_<commit>; reused if it exists at COMMIT
#
# The cases and the comparison are the script's (today's checkout), only the program is COMMIT's;
# the file records which engine wrote each reference. Build with -j2 (PTSIM_GOLDEN_JOBS).
set -euo pipefail
reference=${1:?usage: nominal_golden.sh pinned|pre_physical [COMMIT] [WORKTREE]}
case $reference in
  pinned) default_commit=HEAD ;;
  pre_physical) default_commit=1e79491 ;;
  *) echo "nominal_golden.sh: unknown reference '$reference' (pinned or pre_physical)" >&2; exit 2 ;;
esac
commit=$(git -C "$(dirname "$0")/.." rev-parse --short "${2:-$default_commit}^{commit}")
repo=$(git -C "$(dirname "$0")/.." rev-parse --show-toplevel)
tree=${3:-${TMPDIR:-/tmp}/ptsim_golden_${commit}}
jobs=${PTSIM_GOLDEN_JOBS:-2}
if [[ ! -d $tree ]]; then
  git -C "$repo" worktree add --detach "$tree" "$commit"
fi
if [[ $(git -C "$tree" rev-parse HEAD) != $(git -C "$repo" rev-parse "$commit^{commit}") ]]; then
  echo "nominal_golden.sh: $tree is not at $commit" >&2
  exit 2
fi
launcher=()
if command -v ccache >/dev/null; then
  launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache -DCMAKE_C_COMPILER_LAUNCHER=ccache)
fi
cmake -S "$tree" -B "$tree/build" -DCMAKE_BUILD_TYPE=Release "${launcher[@]}" >/dev/null
cmake --build "$tree/build" -j"$jobs" --target ptsim
described=$(git -C "$repo" log -1 --format='%h (%ad)' --date=short "$commit")
/usr/bin/python3 "$repo/tests/cli/nominal_golden_test.py" --ptsim "$tree/build/ptsim" \
  --write "$repo/tests/cli/nominal_golden.json" --reference "$reference" \
  --engine "ptsim of commit $described"

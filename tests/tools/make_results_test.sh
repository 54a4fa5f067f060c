#!/usr/bin/env bash
# Test of tools/make_results --smoke and tools/results_table.py, in a temporary directory (the
# committed results/ are never touched).
#   bash tests/tools/make_results_test.sh PTSIM_EXE SOURCE_DIR
set -euo pipefail
ptsim="$1" src="$2"
tmp="$(mktemp -d "${TMPDIR:-/tmp}/ptsim_make_results_test.XXXXXX")"
trap 'rm -rf "$tmp"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }

# The committed results must not change.
committed_before="$(ls -l --time-style=full-iso "$src/results" 2>/dev/null || true)"

bash "$src/tools/make_results" --smoke --out "$tmp/out" --ptsim "$ptsim" >"$tmp/log" 2>&1 ||
  { cat "$tmp/log"; fail "make_results --smoke exited $?"; }

readme="$tmp/out/README.md"
[ -s "$readme" ] || fail "no README.md"
grep -q '^| paper'"'"'s claim | scenario (figures) | measured | criterion | verdict |$' "$readme" ||
  fail "README.md has no claims table"
n_claims=$(grep -cE '^\| \([a-m]\) .*\| (holds|\*\*does not hold\*\*) \|$' "$readme" || true)
[ "$n_claims" -eq 17 ] || { cat "$readme"; fail "expected 17 evaluated claims, got $n_claims"; }
grep -q 'not evaluated' "$readme" && fail "README.md has claims not evaluated"
grep -q 'Smoke mode' "$readme" || fail "README.md does not say it is a smoke run"
grep -q '^## Robustness study' "$readme" || fail "README.md lacks the robustness study section"
[ "$(grep -cE '^\| (ct|fxt|tv|lin) \| ' "$readme")" -eq 32 ] || fail "the study table should have 32 cells"
grep -q 'input-delay (predictor) simulator' "$readme" &&
  fail "README.md lists input-delay experiments as not reproduced"
n_h5=$(find "$tmp/out/data" -name '*.h5' | wc -l)
n_plants=$(find "$src/scenarios" -name 'plant_*.yaml' | wc -l)
# The plant library (scenarios/README.md): every plant settles at T, one run file each.
[ "$n_h5" -eq $((19 + n_plants)) ] ||
  fail "expected 17 run files, the study's and the oscillator accuracy study's sweep files and $n_plants plant run files, got $n_h5"
grep -q '^## Settling-time accuracy' "$readme" || fail "README.md lacks the accuracy study section"
# The smoke accuracy study: the oscillator's 8 rtol rows, 3 consistent and 3 explicit rows.
[ "$(grep -cE '^\| accuracy_study_oscillator \| rtol 1e-[0-9]+ \| 18/18 \| ' "$readme")" -eq 8 ] ||
  fail "expected 8 settled rtol rows of the oscillator accuracy study"
[ -s "$tmp/out/figures/accuracy_study.png" ] || fail "no accuracy study figure"
grep -q '^## Plant library' "$readme" || fail "README.md lacks the plant library section"
[ "$(grep -cE '^\| `plant_[a-z0-9_]+` \| [0-9]+, [0-9]+ \| .* \| holds \|$' "$readme")" -eq "$n_plants" ] ||
  fail "expected $n_plants plants settling at T in the plant table"
[ "$(grep -cE '^\| `plant_[a-z0-9_]+` \| - \| - \| \*\*design failed\*\* \(exit 1\): ' "$readme")" -eq 0 ] ||
  fail "expected no plant whose design fails"
[ -s "$tmp/out/figures/oscillator_nominal_run0.png" ] || fail "no figure for oscillator_nominal"

# The verdicts are computed: with a larger residual for x0 = 0.2, claim (e) does not hold.
mkdir "$tmp/altered"
cp "$tmp/out/data/"*.h5 "$tmp/out/data/"*.err "$tmp/altered/"
/usr/bin/python3 -c 'import h5py, sys; h5py.File(sys.argv[1], "r+")["runs/0"].attrs["final_residual"] = 1.0' \
  "$tmp/altered/oscillator_noise_x0_0.2.h5"
/usr/bin/python3 "$src/tools/results_table.py" --data "$tmp/altered" --figures "$tmp/out/figures" \
  --out "$tmp/altered.md" >/dev/null || fail "results_table.py on the altered data failed"
grep -E '^\| \(e\) .*\| \*\*does not hold\*\* \|$' "$tmp/altered.md" >/dev/null ||
  fail "claim (e) should not hold with a larger residual for x0 = 0.2"
n_holds=$(grep -c '| holds |$' "$readme")
[ "$(grep -c '| holds |$' "$tmp/altered.md")" -eq $((n_holds - 1)) ] ||
  fail "only claim (e) should change its verdict"

# A missing run file: the table is still written, the claim is "not evaluated", exit code 1.
rm "$tmp/out/data/oscillator_noise_x0_0.7.h5"
rc=0
/usr/bin/python3 "$src/tools/results_table.py" --data "$tmp/out/data" --figures "$tmp/out/figures" \
  --out "$tmp/partial.md" >/dev/null 2>"$tmp/err" || rc=$?
[ "$rc" -eq 1 ] || fail "results_table.py with a missing file exited $rc, expected 1"
grep -q '(e) measurement noise | `oscillator_noise_x0_0.7` | - | - | not evaluated' "$tmp/partial.md" ||
  fail "the noise claim should be 'not evaluated' without its data"

# Bad usage: exit code 2.
rc=0
bash "$src/tools/make_results" --no-such-option >/dev/null 2>&1 || rc=$?
[ "$rc" -eq 2 ] || fail "make_results --no-such-option exited $rc, expected 2"
rc=0
bash "$src/tools/make_results" --smoke --out "$tmp/x" --ptsim "$tmp/no-ptsim" >/dev/null 2>&1 || rc=$?
[ "$rc" -eq 2 ] || fail "make_results with a missing ptsim exited $rc, expected 2"

[ "$committed_before" = "$(ls -l --time-style=full-iso "$src/results" 2>/dev/null || true)" ] ||
  fail "the committed results/ directory was modified"
echo "make_results_test: ok"

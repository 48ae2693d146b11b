#!/usr/bin/env bash
# Runs the chunks of runs.tsv that results.jsonl does not yet hold, one at a
# time; start one worker per core. Each chunk is claimed in $STATE so that
# workers do not run the same chunk; a chunk cut off (the claim without a
# result) is run again by the next worker started after removing its claim.
#
#   DESPOT_REF=/path/to/despot POMDP_BIN=/path/to/pomdp STATE=/tmp/state ./run.sh
#
# DESPOT_REF is a built AdaCompNUS/despot checkout (`make core`, then `make`
# in examples/cpp_models/rock_sample and examples/cpp_models/tag); POMDP_BIN
# is this project's release binary.
set -u
here=$(cd "$(dirname "$0")" && pwd)
: "${DESPOT_REF:?}" "${POMDP_BIN:?}" "${STATE:?}"
mkdir -p "$STATE/logs"
results="$here/results.jsonl"
touch "$results"

command_for() { # side planner problem seconds seed episodes
  local side=$1 planner=$2 problem=$3 t=$4 seed=$5 n=$6
  if [ "$side" = ref ]; then
    local solver=""
    [ "$planner" = pomcp ] && solver="--solver POMCP"
    case $problem in
      rs78) echo "$DESPOT_REF/examples/cpp_models/rock_sample/rock_sample --size 7 --number 8 -t $t --runs $n -r $seed -v 3 $solver" ;;
      rs1111) echo "$DESPOT_REF/examples/cpp_models/rock_sample/rock_sample --size 11 --number 11 -t $t --runs $n -r $seed -v 3 $solver" ;;
      tag) echo "$DESPOT_REF/examples/cpp_models/tag/tag -t $t --runs $n -r $seed -v 3 $solver" ;;
    esac
  else
    local model bounds=""
    case $problem in
      rs78) model=gen:rocksample-7-8-stay ;;
      rs1111) model=gen:rocksample-11-11-stay ;;
      tag) model=gen:tag-ends ;;
    esac
    [ "$planner" = despot ] && [ "$problem" != tag ] && bounds="--bounds mdp-blind"
    # POMCP with RockSample's preferred actions, as the reference's
    # default RockSample prior gives its POMCP.
    [ "$planner" = pomcp-knowledge ] && planner=pomcp && bounds="--knowledge"
    echo "$POMDP_BIN --threads 1 evaluate $model --online $planner $bounds --per-step $t --clock cpu --episodes $n --seed $seed --horizon 90 --json"
  fi
}

grep -v '^#' "$here/runs.tsv" | while IFS=$'\t' read -r name side planner problem t seed n; do
  [ -z "$name" ] && continue
  grep -q "\"name\":\"$name\"" "$results" && continue
  mkdir "$STATE/$name.claim" 2>/dev/null || continue
  cmd=$(command_for "$side" "$planner" "$problem" "$t" "$seed" "$n")
  echo "$(date -u +%FT%TZ) START $name: $cmd" >> "$STATE/driver.log"
  $cmd > "$STATE/logs/$name.out" 2> "$STATE/logs/$name.err" < /dev/null
  rc=$?
  if [ $rc -eq 0 ]; then
    line=$(python3 "$here/parse.py" "$name" "$side" "$planner" "$problem" "$t" "$seed" "$STATE/logs/$name.out" "$STATE/logs/$name.err")
    if [ -n "$line" ]; then
      flock "$results" sh -c "printf '%s\n' '$line' >> '$results'"
    fi
  fi
  echo "$(date -u +%FT%TZ) END $name rc=$rc" >> "$STATE/driver.log"
done

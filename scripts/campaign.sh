#!/usr/bin/env bash
# The repository's habit around `pear sweep --suite`: run a suite from one fixed commit and commit each
# finished run into git.
#
#   bash scripts/campaign.sh SUITE [REV]     e.g.  bash scripts/campaign.sh paper-table
#
# SUITE names suites/SUITE.toml; REV is a commit (default HEAD). The commit is checked out in its own git
# worktree with its own .venv (edits in progress here cannot reach a running job), where `pear sweep
# --suite` runs the jobs JOBS at a time (default 2, one torch thread each; JOBS=1 gives a job both
# threads; the paper-preset suite runs alone; THREADS sets the torch threads per job, e.g. THREADS=1 JOBS=1
# for two campaigns side by side), collects the demo files they need, skips finished jobs,
# resumes killed ones, and gathers each finished run's small files into results/SUITE/<run>/ of this
# checkout, which this script commits (that path only) as they appear. Rerun the same command to continue
# after a kill or on a fresh machine: gathered runs are skipped. CAMPAIGN_UNTIL (08:10, or
# '2026-12-24 08:10') starts no job after it and lets the running ones finish.
{  # read whole before it runs: an edit of this file cannot reach a running campaign
set -euo pipefail
MAIN=$(cd "$(dirname "$0")/.." && pwd)
SUITE=${1:?usage: campaign.sh SUITE [REV]}
[ -f "$MAIN/suites/$SUITE.toml" ] || {
  echo "error: unknown suite $SUITE (choose: $(cd "$MAIN/suites" && ls *.toml | sed 's/\.toml$//' | paste -sd, | sed 's/,/, /g'))" >&2; exit 2; }
REV=$(git -C "$MAIN" rev-parse --verify "${2:-HEAD}^{commit}")
WT=${CAMPAIGN_WORKTREE:-$MAIN/../campaign-${REV:0:12}}
JOBS=${JOBS:-2}
[ "$SUITE" != paper-preset ] || JOBS=1
THREADS=${THREADS:-$(( JOBS >= 2 ? 1 : 2 ))}

[ -d "$WT" ] || git -C "$MAIN" worktree add --detach "$WT" "$REV"
[ "$(git -C "$WT" rev-parse HEAD)" = "$REV" ] || { echo "error: $WT is not at $REV" >&2; exit 2; }
[ -f "$WT/suites/$SUITE.toml" ] || { echo "error: ${REV:0:12} has no suites/$SUITE.toml" >&2; exit 2; }
[ -x "$WT/.venv/bin/pear" ] || (cd "$WT" && bash scripts/install.sh --no-demo)
cd "$WT"

revision_of() {  # the commit a gathered run was made at (another campaign of this suite may have made it)
  .venv/bin/python -c 'import json, sys; print(json.load(open(sys.argv[1]))["starts"][0]["git"]["revision"][:12])' \
    "$1/provenance.json" 2> /dev/null || echo "${REV:0:12}"
}

commit_new() {  # every gathered run not yet in git, one commit each (serialised with the other campaigns)
  for dir in "$MAIN/results/$SUITE"/*/; do
    [ -d "$dir" ] || continue
    local path="results/$SUITE/$(basename "$dir")"
    git -C "$MAIN" ls-files --error-unmatch "$path/metrics.jsonl" > /dev/null 2>&1 && continue
    flock "$MAIN/.git/campaign.lock" sh -c 'git -C "$1" add "$2" && git -C "$1" commit -q -m "$3" -- "$2"' _ \
      "$MAIN" "$path" "results: $path (campaign at $(revision_of "$dir"))" && echo "$(basename "$dir"): committed" \
      || echo "$(basename "$dir"): not committed yet (git busy); the next round retries" >&2
  done
}
( while sleep 60; do commit_new; done ) & committer=$!
trap 'kill "$committer" 2> /dev/null || true' EXIT
status=0
.venv/bin/pear sweep --suite "suites/$SUITE.toml" --out "runs/$SUITE" --data data --workers "$JOBS" \
  --threads "$THREADS" --harvest "$MAIN/results/$SUITE" ${CAMPAIGN_UNTIL:+--until "$CAMPAIGN_UNTIL"} < /dev/null || status=$?
commit_new
exit "$status"
}

#!/usr/bin/env bash
# The omega_high sweep on a Slurm cluster: one array task per share of the work units (the chains
# of the spec's grid [sweep] gammas x bandwidths_hz, each cut into --segments K contiguous
# omega_high segments; unit u runs in task u mod TASKS), then one job merging the tasks.
#
#   bash scripts/sweep-slurm.sh submit optimizer/specs/case2-proposed.toml out/sweep 4 --segments 4
#
# submits a 4-task array (task I: `optimizer sweep --spec SPEC --out out/sweep/task-I --task-index I
# --tasks 4 --segments 4`, with --resume when its directory exists) and a merge job that runs after
# every task has ended, however it ended (`optimizer merge out/sweep/task-* --out out/sweep/merged
# --require-complete`): a task that failed for good leaves the merge job failed with a report of the
# missing points (out/sweep/merged/merge-report.txt and the merge log). Arguments after TASKS go to
# every `optimizer sweep` (--segments, --from/--to/--step, --no-warm-start).
# A requeued task (preemption, node failure, `scontrol requeue`) resumes its own directory: no
# point is lost or computed twice. Submitting the same command again resumes every task (finished
# ones compute nothing) and merges again. Logs: out/sweep/logs/task-I.out (appended across
# requeues), out/sweep/logs/merge.out; job ids: out/sweep/slurm-jobs.txt.
# Environment: OPTIMIZER (the binary, default target/release/optimizer; build it first with
# cargo build --release -p optimizer --bin optimizer), SWEEP_CPUS_PER_TASK (default 2, also the
# task's --jobs), SWEEP_SBATCH_ARGS (extra sbatch options, e.g. "--partition=long --time=4:00:00").
#SBATCH --job-name=stage-sweep
#SBATCH --time=02:00:00
#SBATCH --requeue
set -euo pipefail
root=${SWEEP_ROOT:-${SLURM_SUBMIT_DIR:-$(cd "$(dirname "$0")/.." && pwd)}}
bin=${OPTIMIZER:-$root/target/release/optimizer}
usage="usage: sweep-slurm.sh submit SPEC OUT TASKS [SWEEP ARGS..]   (inside the jobs: task SPEC OUT TASKS [ARGS..] | merge OUT)"

case "${1:-}" in
submit)
    spec=${2:?$usage}
    out=${3:?$usage}
    tasks=${4:?$usage}
    shift 4
    [ -x "$bin" ] || { echo "sweep-slurm: $bin is not built (cargo build --release -p optimizer --bin optimizer, or set OPTIMIZER)" >&2; exit 1; }
    [ "$tasks" -ge 1 ] 2>/dev/null || { echo "sweep-slurm: TASKS must be a positive number, not '$tasks'" >&2; exit 2; }
    case "$out" in /*) ;; *) out=$root/$out ;; esac
    case "$spec" in /*) ;; *) spec=$root/$spec ;; esac
    mkdir -p "$out/logs"
    cpus=${SWEEP_CPUS_PER_TASK:-2}
    # shellcheck disable=SC2086 # SWEEP_SBATCH_ARGS is a list of options
    array=$(sbatch --parsable --array=0-$((tasks - 1)) --chdir="$root" --cpus-per-task="$cpus" \
        --output="$out/logs/task-%a.out" --open-mode=append ${SWEEP_SBATCH_ARGS:-} \
        --export=ALL,SWEEP_ROOT="$root",OPTIMIZER="$bin" "$0" task "$spec" "$out" "$tasks" "$@")
    # afterany: the merge also runs when a task failed for good, and reports what is missing.
    # shellcheck disable=SC2086
    merge=$(sbatch --parsable --dependency=afterany:"$array" --chdir="$root" --cpus-per-task=1 \
        --job-name=stage-sweep-merge --output="$out/logs/merge.out" --open-mode=append ${SWEEP_SBATCH_ARGS:-} \
        --export=ALL,SWEEP_ROOT="$root",OPTIMIZER="$bin" "$0" merge "$out")
    printf 'array=%s\nmerge=%s\n' "$array" "$merge" >"$out/slurm-jobs.txt.tmp"
    mv "$out/slurm-jobs.txt.tmp" "$out/slurm-jobs.txt"
    echo "submitted array job $array ($tasks tasks) and merge job $merge; results in $out/merged"
    ;;
task)
    spec=${2:?$usage}
    out=${3:?$usage}
    tasks=${4:?$usage}
    shift 4
    index=${SLURM_ARRAY_TASK_ID:?task mode runs inside a Slurm array job (or set SLURM_ARRAY_TASK_ID)}
    dir="$out/task-$index"
    resume=()
    # A directory with a manifest is this task's earlier run (requeue, resubmission): continue it.
    if [ -e "$dir/sweep.json" ]; then resume=(--resume); fi
    echo "== $(date -u +%FT%TZ) task $index of $tasks (restart ${SLURM_RESTART_COUNT:-0}) on $(hostname -s): $dir ${resume[*]}"
    exec "$bin" sweep --spec "$spec" --out "$dir" --task-index "$index" --tasks "$tasks" \
        --jobs "${SLURM_CPUS_PER_TASK:-1}" "${resume[@]}" "$@"
    ;;
merge)
    out=${2:?$usage}
    echo "== $(date -u +%FT%TZ) merging $out/task-*"
    # The new merge goes next to the old one and replaces it (a merge never writes into results).
    rm -rf "$out/merged.new"
    status=0
    "$bin" merge "$out"/task-* --out "$out/merged.new" --require-complete || status=$?
    if [ -d "$out/merged.new" ]; then
        rm -rf "$out/merged.old"
        if [ -d "$out/merged" ]; then mv "$out/merged" "$out/merged.old"; fi
        mv "$out/merged.new" "$out/merged"
        rm -rf "$out/merged.old"
    fi
    exit "$status"
    ;;
*)
    echo "$usage" >&2
    exit 2
    ;;
esac

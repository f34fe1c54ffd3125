#!/usr/bin/env bash
# The omega_high sweep on a Slurm cluster: one array task per share of the spec's chain grid
# ([sweep] gammas x bandwidths_hz; chain i runs in task i mod N), then one job merging the tasks.
#
#   bash scripts/sweep-slurm.sh submit optimizer/specs/case2-proposed.toml out/sweep 4
#
# submits a 4-task array (each task: `optimizer sweep --task-index I --tasks 4 --out out/sweep/task-I`)
# and a merge job that runs after all of them (`optimizer merge out/sweep/task-* --out out/sweep/merged`).
# A task that is requeued (preemption, node failure, --requeue) resumes its own directory: no point is
# lost or computed twice. Build first: cargo build --release -p optimizer --bin optimizer.
#SBATCH --job-name=stage-sweep
#SBATCH --cpus-per-task=2
#SBATCH --time=02:00:00
#SBATCH --requeue
#SBATCH --output=slurm-%x-%A_%a.out
set -euo pipefail
root=${SWEEP_ROOT:-${SLURM_SUBMIT_DIR:-$(cd "$(dirname "$0")/.." && pwd)}}
bin=${OPTIMIZER:-$root/target/release/optimizer}

case "${1:-}" in
submit)
    spec=${2:?usage: sweep-slurm.sh submit SPEC OUT TASKS}
    out=${3:?usage: sweep-slurm.sh submit SPEC OUT TASKS}
    tasks=${4:?usage: sweep-slurm.sh submit SPEC OUT TASKS}
    mkdir -p "$out"
    array=$(sbatch --parsable --array=0-$((tasks - 1)) --chdir="$root" \
        --export=ALL,SWEEP_ROOT="$root" "$0" task "$spec" "$out" "$tasks")
    sbatch --parsable --dependency=afterok:"$array" --chdir="$root" --job-name=stage-sweep-merge \
        --output="slurm-stage-sweep-merge-%j.out" \
        --wrap "'$bin' merge '$out'/task-* --out '$out/merged'"
    echo "submitted array job $array ($tasks tasks) and its merge job"
    ;;
task)
    spec=${2:?}
    out=${3:?}
    tasks=${4:?}
    index=${SLURM_ARRAY_TASK_ID:?task mode runs inside a Slurm array job (or set SLURM_ARRAY_TASK_ID)}
    dir="$out/task-$index"
    resume=()
    if [ -s "$dir/sweep.jsonl" ]; then resume=(--resume); fi
    exec "$bin" sweep --spec "$spec" --out "$dir" --task-index "$index" --tasks "$tasks" \
        --jobs "${SLURM_CPUS_PER_TASK:-1}" "${resume[@]}"
    ;;
*)
    echo "usage: sweep-slurm.sh submit SPEC OUT TASKS   (or: task SPEC OUT TASKS inside the array)" >&2
    exit 2
    ;;
esac

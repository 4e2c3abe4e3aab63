#!/usr/bin/env bash
# Submits a uam campaign to Slurm: a job array of N shards (shard.sbatch), then the merge
# (merge.sbatch) as a job that starts once every shard has succeeded
# (--dependency=afterok; cancelled if one fails). The result lands in OUT/<campaign name>/.
#
#   examples/slurm/submit.sh CAMPAIGN.toml N OUT [SBATCH OPTIONS...]
#
# SBATCH OPTIONS (e.g. --partition=short --account=me --cpus-per-task=8) go to both jobs.
# OUT must be on a file system that every node sees. The `uam` binary is $UAM if set, else
# `uam` on the PATH; its absolute path is passed to the jobs.
# Prints "ARRAY_JOB_ID MERGE_JOB_ID" on standard output.
set -euo pipefail
if [ $# -lt 3 ]; then
    sed -n '2,13p' "$0" >&2
    exit 2
fi
here=$(cd "$(dirname "$0")" && pwd)
file=$(realpath "$1")
n=$2
out=$(realpath -m "$3")
shift 3
case $n in
    '' | *[!0-9]* | 0) echo "N must be a whole number >= 1, not '$n'" >&2; exit 2 ;;
esac
UAM=$(command -v "${UAM:-uam}") || { echo "no uam binary: set UAM or put uam on the PATH" >&2; exit 2; }
export UAM
mkdir -p "$out/logs"
array=$(sbatch --parsable --array=1-"$n" --output="$out/logs/shard-%A_%a.out" "$@" \
    "$here/shard.sbatch" "$file" "$n" "$out")
array=${array%%;*} # --parsable prints "id" or "id;cluster"
# If a shard fails, the dependency can never be met: Slurm then cancels the merge.
merge=$(sbatch --parsable --dependency=afterok:"$array" --kill-on-invalid-dep=yes --output="$out/logs/merge-%j.out" "$@" \
    "$here/merge.sbatch" "$n" "$out")
merge=${merge%%;*}
echo "submitted: shards = job array $array (1-$n), merge = job $merge; logs in $out/logs" >&2
echo "$array $merge"

#!/usr/bin/env bash
# One shard of a uam campaign: task I of a job array of N tasks runs
#   uam campaign CAMPAIGN.toml --shard I/N --out OUT/shards/I
# (a contiguous slice of the cases; the results do not depend on how the campaign is cut).
#
# Submitted by submit.sh, or by hand:
#   sbatch --array=1-N shard.sbatch CAMPAIGN.toml N OUT
# The `uam` binary is $UAM if set, else `uam` on the PATH (of the compute node).
#SBATCH --job-name=uam-shard
#SBATCH --cpus-per-task=2
#SBATCH --time=01:00:00
set -euo pipefail
if [ $# -ne 3 ] || [ -z "${SLURM_ARRAY_TASK_ID:-}" ]; then
    echo "usage: sbatch --array=1-N shard.sbatch CAMPAIGN.toml N OUT" >&2
    exit 2
fi
file=$1
n=$2
out=$3
i=$SLURM_ARRAY_TASK_ID
# With its figures: the merge takes each controller's worst case (in 3-D on the page) from
# the shard that ran it (worst/<controller>.json); without them the merged page lacks it.
exec "${UAM:-uam}" campaign "$file" --shard "$i/$n" --out "$out/shards/$i" \
    --threads "${SLURM_CPUS_PER_TASK:-1}" --quiet

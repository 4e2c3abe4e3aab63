#!/usr/bin/env bash
# The merge of a sharded uam campaign: joins the N shard folders OUT/shards/*/<campaign>/
# into OUT/<campaign>/, the same folder as `uam campaign CAMPAIGN.toml --out OUT` on one
# machine. Submitted by submit.sh after the shards' job array:
#   sbatch --dependency=afterok:ARRAY_JOB_ID merge.sbatch N OUT
#SBATCH --job-name=uam-merge
#SBATCH --cpus-per-task=1
#SBATCH --time=00:30:00
set -euo pipefail
if [ $# -ne 2 ]; then
    echo "usage: sbatch --dependency=afterok:ARRAY_JOB_ID merge.sbatch N OUT" >&2
    exit 2
fi
n=$1
out=$2
shopt -s nullglob
dirs=("$out"/shards/*/*/)
if [ "${#dirs[@]}" -ne "$n" ]; then
    echo "expected $n shard folders under $out/shards, found ${#dirs[@]}" >&2
    exit 1
fi
exec "${UAM:-uam}" campaign merge "${dirs[@]}" --out "$out"

#!/usr/bin/env bash
# Multi-node training under Slurm: one task per GPU, Lightning reads the Slurm environment.
#
#   sbatch --nodes=2 scripts/slurm/train.sbatch experiment=jrdb_reid
#   sbatch --nodes=1 --gpus-per-node=8 --ntasks-per-node=8 scripts/slurm/train.sbatch experiment=jrdb_reid
#
# Everything after the script name goes to jrmot_train.train as Hydra overrides. Slurm's node and
# task counts are passed on as trainer.num_nodes / trainer.devices so the two always agree.
#SBATCH --job-name=jrmot-train
#SBATCH --nodes=1
#SBATCH --ntasks-per-node=4
#SBATCH --gpus-per-node=4
#SBATCH --cpus-per-task=8
#SBATCH --mem=0
#SBATCH --time=12:00:00
#SBATCH --signal=SIGUSR1@120
#SBATCH --output=logs/slurm/%x-%j.out
set -euo pipefail

cd "${SLURM_SUBMIT_DIR:-$(dirname "$0")/../..}"
mkdir -p logs/slurm
PYTHON="${PYTHON:-.venv/bin/python}"

# One run folder for every rank on every node: decided once here, before srun starts the tasks
# (each task composes its own config, so ${now:...} alone could differ between nodes).
export JRMOT_RUN_ID="${JRMOT_RUN_ID:-$(date +%Y-%m-%d_%H-%M-%S)_job${SLURM_JOB_ID:-local}}"
export OMP_NUM_THREADS="${SLURM_CPUS_PER_TASK:-8}"

nodes="${SLURM_JOB_NUM_NODES:-1}"
tasks_per_node="${SLURM_NTASKS_PER_NODE:-4}"
tasks_per_node="${tasks_per_node%%(*}"  # "4(x2)" -> "4"

echo "[train.sbatch] run id ${JRMOT_RUN_ID}: ${nodes} node(s) x ${tasks_per_node} task(s)"
srun --kill-on-bad-exit=1 "$PYTHON" -m jrmot_train.train \
  trainer=ddp trainer.num_nodes="${nodes}" trainer.devices="${tasks_per_node}" \
  "$@"

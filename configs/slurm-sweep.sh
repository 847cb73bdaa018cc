#!/bin/bash
# A Slurm batch script for a sweep (docs/sweep.md, "Running on a cluster").
#
#   sbatch configs/slurm-sweep.sh                      # configs/grid.json
#   sbatch configs/slurm-sweep.sh configs/ensemble.json
#
# Submit from the repository's top folder after `make`. A job that hits its
# time limit or is preempted gets SIGTERM: each rank checkpoints its run in
# flight (docs/sweep.md, "Stopping"), and submitting the same script again
# (or --requeue) continues those runs and keeps the finished ones
# (OUTPUT.parts/). A crash loses only the runs in flight.
#SBATCH --job-name=filament-sweep
#SBATCH --ntasks=32
#SBATCH --cpus-per-task=1
#SBATCH --mem-per-cpu=1G
#SBATCH --time=02:00:00
#SBATCH --output=sweep-%j.log
#SBATCH --requeue
set -euo pipefail

config=${1:-configs/grid.json}
cd "${SLURM_SUBMIT_DIR:-.}"
mkdir -p runs

# One simulation per task: keep any threaded BLAS from oversubscribing cores.
export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1

# Open MPI's mpirun takes the task count and hosts from the allocation; with a
# PMIx-enabled Slurm, `srun bin/sweep "$config"` works as well. Only rank 0
# writes files, so the output folder needs to be on rank 0's node only; every
# node needs bin/sweep (and any initial shape file a scene names).
# mpirun kills the ranks 1 s after passing on Slurm's SIGTERM unless told
# otherwise: 25 s (below Slurm's default KillWait, 30 s) to checkpoint.
mpirun --mca odls_base_sigkill_timeout 25 bin/sweep --checkpoint 300 "$config" \
    > "runs/sweep-${SLURM_JOB_ID:-local}.json"

#!/bin/bash
# A tetragel campaign as one SLURM job: rank 0 runs the campaign, the other ranks one realisation
# each (docs/cluster.md). Submit, and resubmit the same way to resume:
#   sbatch scripts/slurm-example.sh campaigns/rate_sweep.json
#SBATCH --job-name=tetragel
#SBATCH --ntasks=65              # 64 solver ranks + rank 0
#SBATCH --cpus-per-task=1        # one single-threaded solver per rank
#SBATCH --time=48:00:00
#SBATCH --output=tetragel-%j.out
set -euo pipefail

CAMPAIGN=${1:?usage: sbatch scripts/slurm-example.sh CAMPAIGN.json}
ROOT=${SLURM_SUBMIT_DIR:-$PWD}
TETRAGEL=${TETRAGEL:-$ROOT/build/bin/tetragel}  # the same path on every node (tetragel-solver next to it)
RESULTS=${RESULTS:-$ROOT/results}               # shared by all nodes
DB=${DB:-$RESULTS/tetragel.db}                  # opened by rank 0 only
export OMP_NUM_THREADS=1

# exec: the batch system's SIGTERM (scancel, time limit) reaches the launcher, which passes it to
# the ranks; rank 0 then stops the solvers and re-queues their jobs.
case ${LAUNCHER:-mpirun} in
  mpirun)  # Open MPI's mpirun takes the nodes and slots from the SLURM allocation
    exec mpirun --bind-to core "$TETRAGEL" run --mpi "$CAMPAIGN" --db "$DB" --results "$RESULTS" ;;
  srun)    # direct launch; --mpi=pmix or pmi2, whichever `srun --mpi=list` offers
    exec srun --kill-on-bad-exit=1 --mpi="${SRUN_MPI:-pmix}" \
      "$TETRAGEL" run --mpi "$CAMPAIGN" --db "$DB" --results "$RESULTS" ;;
  *) echo "LAUNCHER must be mpirun or srun" >&2; exit 2 ;;
esac

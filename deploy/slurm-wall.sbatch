#!/usr/bin/env bash
# Example batch job for a display wall on a Slurm cluster: the wall's render nodes are reserved
# as one job, one task per tile. Adjust the node list to the hosts in the wall config (Slurm
# must place rank r on the host that drives tile r; the config lists them in rank order).
#
#   sbatch deploy/slurm-wall.sbatch config/walls/paper-4x4.toml [extra pw-server options]
#
# Options on the sbatch command line override the #SBATCH lines below (e.g. a test on one node:
# sbatch --nodes=1 --ntasks=4 --ntasks-per-node=4 --nodelist=NODE deploy/slurm-wall.sbatch ...).
#
#SBATCH --job-name=pointwall-wall
#SBATCH --nodes=16
#SBATCH --ntasks=16
#SBATCH --ntasks-per-node=1
#SBATCH --nodelist=render[01-16]
#SBATCH --time=04:00:00
#SBATCH --exclusive
set -euo pipefail
WALL=${1:-config/walls/paper-4x4.toml}
shift || true
cd "${SLURM_SUBMIT_DIR:-.}"
SERVER=${PW_SERVER:-$PWD/build/bin/pw-server}
# Check the model of every rank first, each task its own rank's path on its node (one line per
# missing model, then stop).
srun bash -c '
  r=$SLURM_PROCID
  model=$("'"$SERVER"'" --wall "'"$WALL"'" --list-tiles | awk -F"\t" -v r=$r "\$1==r {print \$6}")
  [ -e "$model" ] || { echo "host $(hostname) (rank $r): model $model not found"; exit 1; }'
# Each rank sets DISPLAY from its tile in the config; X servers must already run on the nodes.
# Slurm's MPI plugin (pmix) starts the ranks; with Open MPI's mpirun use deploy/launch-cluster.sh.
srun --mpi=pmix --cpu-bind=none "$SERVER" --wall "$WALL" --hang-timeout 30 "$@"

#!/usr/bin/env bash
# Whole-program timings of the distributed flatten (docs/distributed.md): the one-process
# flatten (no mpirun: Auto's solver), then `mpirun -n R isoparam flatten --distributed` for
# R = 1 and 2 (BoomerAMG inside GMRES) on
# the same input, best of REPEAT runs each (alternating), and the per-rank phases and bytes
# sent from the report's `distributed` key of the best run.
# Usage: bench/distributed_bench.sh BUILD_DIR [INPUT] [extra flatten args...]
#   default INPUT synthetic:example1:256 with --brick 16; REPEAT (3).
set -euo pipefail
build="${1:?usage: $0 BUILD_DIR [INPUT] [flatten args]}"
shift
input="${1:-synthetic:example1:256}"
[[ $# -gt 0 ]] && shift
args=("$@")
[[ ${#args[@]} -eq 0 ]] && args=(--brick 16)
repeat="${REPEAT:-3}"
bin="$build/tools/isoparam"
out="$(mktemp -d)"
trap 'rm -rf "$out"' EXIT
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
export OMPI_MCA_btl_vader_single_copy_mechanism=none OMPI_MCA_rmaps_base_oversubscribe=1
# Waiting ranks yield the core (on a loaded or oversubscribed machine busy polling took
# 2.7x the solve time at 2 ranks: 4.8 s against 1.8 s, one run each).
export OMPI_MCA_mpi_yield_when_idle=1
run() {  # name, command...: wall seconds to stdout, report in $out/name.json if best
  local name="$1"; shift
  local t0 t1
  t0=$(date +%s.%N)
  "$@" "$input" "${args[@]}" -o "$out/$name.ply" --report "$out/$name.try.json" >/dev/null
  t1=$(date +%s.%N)
  echo "$t1 - $t0" | bc
}
declare -A best
for ((i = 0; i < repeat; ++i)); do
  for name in one mpi1 mpi2; do
    case $name in
      one) t=$(run one "$bin" flatten) ;;
      mpi1) t=$(run mpi1 mpirun -n 1 "$bin" flatten --distributed) ;;
      mpi2) t=$(run mpi2 mpirun -n 2 "$bin" flatten) ;;
    esac
    if [[ -z "${best[$name]:-}" ]] || (( $(echo "$t < ${best[$name]}" | bc) )); then
      best[$name]=$t
      cp "$out/$name.try.json" "$out/$name.json"
    fi
  done
done
for name in one mpi1 mpi2; do
  /usr/bin/python3 - "$name" "${best[$name]}" "$out/$name.json" <<'PY'
import json, sys
name, wall, path = sys.argv[1], float(sys.argv[2]), sys.argv[3]
j = json.load(open(path))
s = j["solve"]
print(f"{name}: wall {wall:.2f} s (best), {j['mesh']['unknowns']} unknowns, solver {s['solver']}, "
      f"{s['iterations']} iterations, residual {s['relative_residual']:.2e}, "
      f"setup {s['setup_seconds']:.3f} s, solve {s['solve_seconds']:.3f} s; "
      f"library total {j['timings']['total']:.3f} s")
for r in j.get("distributed", {}).get("per_rank", []):
    t = r["seconds"]
    print(f"  rank {r['rank']}: {r['owned_vertices']} owned + {r['ghost_vertices']} ghost vertices, "
          f"{r['unknowns']} unknowns, {r['bytes_sent']} bytes sent; s: extract {t['extract']:.3f} "
          f"topology {t['topology']:.3f} boundary {t['boundary']:.3f} assemble {t['assemble']:.3f} "
          f"solve {t['solve']:.3f} gather {t['gather']:.3f} total {t['total']:.3f}")
PY
done

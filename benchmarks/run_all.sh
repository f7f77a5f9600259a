#!/usr/bin/env bash
# Run every benchmark, side by side comparisons inside each, and keep the figures as JSON.
# By hand, not in CI: `bash benchmarks/run_all.sh [--quick]`. Results: benchmarks/results/.
set -euo pipefail
cd "$(dirname "$0")/.."
out=benchmarks/results
mkdir -p "$out"
secs=60
[ "${1:-}" = "--quick" ] && secs=20

echo "== offline: drillstring-sim core vs solve_ivp DOP853 at matched accuracy"
python benchmarks/bench_offline.py --json "$out/offline.json"
echo "== offline bags: drillstring-sim -o against the same command without -o (500 s, 3600 s)"
python benchmarks/bench_bag.py --json | tee "$out/bag.txt"
echo "== codec: hand-written XCDR1 vs rosbags vs cyclonedds, per message and bulk"
python benchmarks/bench_codec.py --json | tee "$out/codec.txt"
echo "== real time: plant 1 kHz / controller 100 Hz vs raw DDS ping-pong (${secs} s)"
python benchmarks/bench_realtime.py --seconds "$secs" --json > "$out/realtime.json"
echo "== lockstep rig: drillstring-rig steps/s vs the DDS (and rclpy) ping-pong p50"
python benchmarks/bench_lockstep.py --json > "$out/lockstep.json"
echo "== recorder: joint_states + Float64 topics at 1 kHz (${secs} s)"
python benchmarks/bench_recorder.py --seconds "$secs" --json > "$out/recorder.json"
if [ -f benchmarks/bench_map.py ]; then
  echo "== stick-slip map: batched vs loop of single runs"
  python benchmarks/bench_map.py | tee "$out/map.txt"
  python benchmarks/bench_map.py --scenario config/wells/scenarios/well_b_pd.yaml --n 6 \
    --duration 30 --stride 6 | tee "$out/map_well.txt"
fi
echo "== distributed string: 1 ms steps of the 3 km preset, largest grid within 1 ms, accuracy"
python benchmarks/bench_distributed.py | tee "$out/distributed.txt"
echo "== bit-speed observer: errors against the true bit speed on the Well B scenarios"
python benchmarks/observer_errors.py | tee "$out/observer.txt"
echo "figures in $out/"

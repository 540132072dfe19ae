#!/usr/bin/env bash
# Regenerates the figures in docs/ and prints the numbers README and docs/ quote: the default
# demonstrations (Figs. 4–5; those the shipped model learned from too), the preliminary experiment (Figs. 9–10) and the default
# erasing and cucumber sweeps of the shipped model against motion copying (Figs. 13–18,
# 20), and the viewer screenshot when Xvfb and rerun are installed. About 2 minutes on 2 cores. Usage: scripts/figures.sh [simbench]
# (The Bode diagram comes from scripts/calibration.sh; the loss curve from `train`.)
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
bin=${1:-$root/target/release/simbench}
out=$root/out/figures
mkdir -p "$out" "$root/docs"
cd "$root"

"$bin" collect --out "$out/demos" --force
"$bin" plot dataset "$out/demos" --force
cp "$out/demos/plots/theta_s1.png" docs/demos-theta_s1.png
cp "$out/demos/plots/tau_s1.png" docs/demos-tau_s1.png
cp "$out/demos/plots/tau_s1_amplitude.png" docs/demos-tau_s1_amplitude.png
"$bin" collect --scenario scenarios/collect-erased-cells.toml --out "$out/demos-erased-cells" --force
"$bin" plot dataset "$out/demos-erased-cells" --force
cp "$out/demos-erased-cells/plots/tau_s1_amplitude.png" docs/demos-erased-cells-tau_s1_amplitude.png

"$bin" replay --out "$out/replay" --force
cp "$out/replay/replay_theta_s1.png" docs/replay-theta_s1.png

"$bin" sweep --force --out "$out/sweep"
for h in 3.50 4.70 5.60 6.90 7.60; do cp "$out/sweep/success_at_${h}cm.png" "docs/sweep-success-at-${h}cm.png"; done
cp "$out/sweep/success_map.png" docs/sweep-success-map.png
cp "$out/sweep/frequency.png" docs/sweep-frequency.png
cp "$out/sweep/traces_theta_s1_nn.png" docs/sweep-traces-theta_s1-nn.png
cp "$out/sweep/traces_theta_s1_motion-copy.png" docs/sweep-traces-theta_s1-motion-copy.png

"$bin" sweep --force --grid scenarios/sweep-slice.toml --out "$out/sweep-slice"
cp "$out/sweep-slice/success_cucumber.png" docs/slice-success.png

if command -v xvfb-run > /dev/null && command -v rerun > /dev/null; then
    scripts/screenshot.sh "$bin"
else
    echo "skipped the viewer screenshot: scripts/screenshot.sh needs xvfb-run and rerun" >&2
fi

echo "figures in docs/; reports in $out/sweep/report.md and $out/sweep-slice/report.md"

#!/usr/bin/env bash
# The README's screenshot: a recorded erasing trial opened in the Rerun viewer with the
# layout the recording carries, taken headless on Mesa's software Vulkan. Needs Xvfb and
# Mesa (Debian: `apt-get install xvfb mesa-vulkan-drivers`), the viewer (`pip install
# rerun-sdk==0.36.3`) and Pillow to scale it. About 15 s. Usage: scripts/screenshot.sh [simbench]
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
bin=${1:-$root/target/release/simbench}
out=$root/out/figures/screenshot
mkdir -p "$out"
rm -f "$out/shot.png"
"$bin" erase --height 7.6 --freq 1.95 --record "$out/trial.rrd" > /dev/null
# the viewer saves the picture and then, headless, fails on quitting (exit 102): the file
# is what counts
xvfb-run -a -s "-screen 0 1600x1000x24" rerun --renderer vulkan --window-size 1600x1000 \
    --screenshot-to "$out/shot.png" "$out/trial.rrd" > "$out/viewer.log" 2>&1 || true
if [ ! -s "$out/shot.png" ]; then
    echo "screenshot: the viewer wrote no picture (see $out/viewer.log)" >&2
    exit 1
fi
python3 - "$out/shot.png" "$root/docs/rerun-erase-trial.png" <<'PY'
import sys
from PIL import Image
img = Image.open(sys.argv[1]).convert("RGB")
img.resize((1600, round(1600 * img.height / img.width)), Image.LANCZOS).save(sys.argv[2], optimize=True)
PY
echo "docs/rerun-erase-trial.png"

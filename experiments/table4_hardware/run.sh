#!/usr/bin/env bash
# Table IV: what streaming U-VIO and DU-VIO (paper network, 512 x 256, MobileNet-v2 dehazer) costs the
# machine. On a GPU: time per frame, power, GPU use, GPU memory and temperature through NVML; on a
# CPU: time per frame, CPU time, CPU use and peak RSS. Usage: run.sh OUT.json [FRAMES]
set -euo pipefail
duvio-bench --json --parts hardware --hardware-frames "${2:-100}" > "$1"
cat "$1"

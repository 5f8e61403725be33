#!/bin/bash
# Export a tracker checkpoint and run the 30-s gesture script through the full runtime (physics, no
# real-time pacing) on seeds 0-2 (SEEDS="..." for others); prints falls and the per-command table of `textop replay`.
# MODEL=path picks the generator (default: the bundled one).
# usage: reports/session4/probe_policy.sh CKPT.pt|POLICY.onnx NAME ["SCRIPT"]
set -e
src=$1; name=$2; script=${3:-"stand:6, wave right hand:8, raise up left hand:8, wave both hands:8"}
if [[ $src == *.pt ]]; then .venv/bin/textop track export "$src" --out runs/probe/$name.onnx >/dev/null 2>&1; pol=runs/probe/$name.onnx; else pol=$src; fi
for seed in ${SEEDS:-0 1 2}; do
  .venv/bin/textop run ${MODEL:+--model "$MODEL"} --script "$script" --no-realtime --headless --policy "$pol" --seed $seed \
    --record runs/probe/${name}_$seed > runs/probe/${name}_$seed.log 2>&1 || true
  echo "seed $seed: $(python3 -c "import json;s=json.load(open('runs/probe/${name}_$seed/summary.json'));t=s['safety_trips'];print('fall at %.1f s'%t[0]['time'] if t else 'no fall', 'min pelvis', s['min_pelvis_height_m'])")"
  .venv/bin/textop replay runs/probe/${name}_$seed 2>&1 | grep " s " | sed 's/^INFO textop.run: //'
done

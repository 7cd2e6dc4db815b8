#!/usr/bin/env bash
# Regenerate the phase portraits shown in the README (paper Fig. 2 A-C and the controllers identified
# in the paper's Tables II and III), as PNG and SVG, into docs/figures/.
# Usage: bash scripts/figures.sh            (from the repository root)
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --quiet
bin=target/release/comzmp
out=docs/figures
mkdir -p "$out"
w=3.1304951685 # sqrt(9.8): the paper's Fig. 2
box=(--x-range -0.3,0.3 --xd-range -1.2,1.2)
fig2=(--omega "$w" --zmp-min -0.1 --zmp-max 0.1)
for spec in "a 0.2,0.6 A" "b 0.5,1.0 B" "c 0.2,2.0 C"; do
  set -- $spec
  for ext in png svg; do
    "$bin" portrait "${fig2[@]}" --poles "$2" "${box[@]}" \
      --title "Fig. 2($3): q1, q2 = $2" -o "$out/fig2$1.$ext"
  done
  "$bin" region "${fig2[@]}" --poles "$2" "${box[@]}" | sed -n 's/^strip share */Fig. 2('"$3"') strip share: /p'
done
t2=(--omega 2.27 --zmp-min -0.22 --zmp-max 0.21 --gains 2.03,0.67)
t3=(--omega 2.74 --zmp-min -0.20 --zmp-max 0.18 --gains 1.94,0.45)
for ext in png svg; do
  "$bin" portrait "${t2[@]}" --title "Table II: uncontrolled COM height" -o "$out/table2.$ext"
  "$bin" portrait "${t3[@]}" --title "Table III: controlled COM height" -o "$out/table3.$ext"
done
"$bin" region "${t2[@]}" | sed -n 's/^strip share */Table II strip share: /p'
"$bin" region "${t3[@]}" | sed -n 's/^strip share */Table III strip share: /p'


# Loci of a simulated paper session over the true controller (paper Fig. 9 style).
sim=$(mktemp -d)
"$bin" simulate --out "$sim" --seed 1 >/dev/null 2>&1
python3 - "$sim" <<'PY'
import sys, csv, os
d = sys.argv[1]
rows = list(csv.DictReader(open(os.path.join(d, "truth_loci.csv"))))
for cond in ("uncontrolled-height", "controlled-height"):
    with open(os.path.join(d, cond + ".csv"), "w") as f:
        f.write("x,xd,label,trial\n")
        for r in rows:
            if r["condition"] == cond:
                f.write(f"{r['x']},{r['xd']},{r['label']},{r['trial']}\n")
PY
for ext in png svg; do
  "$bin" portrait "${t2[@]}" --loci "$sim/uncontrolled-height.csv" --no-streamlines \
    --title "Simulated session, uncontrolled height (Table II truth): loci by motion type" -o "$out/fig9a.$ext"
  "$bin" portrait "${t3[@]}" --loci "$sim/controlled-height.csv" --no-streamlines \
    --title "Simulated session, controlled height (Table III truth): loci by motion type" -o "$out/fig9b.$ext"
done
rm -rf "$sim"
echo "simulated-session loci written to $out/fig9a.* and fig9b.*"

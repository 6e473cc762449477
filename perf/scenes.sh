#!/bin/sh
# The scenes beyond the paper's sheet (docs/scenes.md): runs each of input/inclined_notch_30,
# inclined_notch_45, centre_crack, offset_notches, notch_and_hole, blocks_high_low and
# blocks_low_high as it is (2 threads, VTU series on), and the fitted law at constant 1.55 and
# 1.65 for the block pair; then measures
#   - the wall time and stop reason of each run;
#   - the kink of the inclined notches: the direction from the notch tip to the tip after 1 and
#     2 mm of growth, against maximum-tangential-stress theory for an inclined crack in a large
#     plate under tension normal to the horizontal (K_II / K_I = tan(angle));
#   - the centre crack's two tip lengths; the block pair's and the constant loads' da/dN.
# Writes out/scenes/<scene>/ and perf/results/scenes.{md,csv}; viz/figures --scenes out/scenes
# draws the figures.
#   SCENES="centre_crack" perf/scenes.sh
set -eu
. "$(dirname "$0")/lib.sh"
perf_build
perf_load_check
scenes=${SCENES:-"inclined_notch_30 inclined_notch_45 centre_crack offset_notches notch_and_hole blocks_high_low blocks_low_high"}
out=out/scenes
mkdir -p $out
for s in $scenes; do
  echo "running $s ..." >&2
  OMP_NUM_THREADS=2 $NICE "$PDFATIGUE" run "input/$s.toml" --out "$out/$s" --quiet 2> "$out/$s.err" ||
    echo "  $s failed: $(cut -c1-300 "$out/$s.err")" >&2
done
case " $scenes " in *" blocks_"*)
  for l in 1.55 1.65; do
    echo "running constant $l ..." >&2
    OMP_NUM_THREADS=2 $NICE "$PDFATIGUE" run input/blocks_high_low.toml --out "$out/constant_$l" --quiet \
      --set loading.blocks=[] --set loading.lambda_bulk=$l --set output.vtu=false 2> "$out/constant_$l.err" || true
  done ;;
esac
$PY - "$out" "$PERF_COMMIT" "$scenes" > "$PERF_RESULTS/scenes.md" 3> "$PERF_RESULTS/scenes.csv" <<'PY'
import csv, json, math, os, sys
out, commit, scenes = sys.argv[1], sys.argv[2], sys.argv[3].split()
rows = csv.writer(os.fdopen(3, "w"))
rows.writerow(["scene", "stop_reason", "steps", "final_cycles", "da_mm", "wall_s", "measure", "value"])

def load(s):
    d = os.path.join(out, s)
    try:
        summ = json.load(open(os.path.join(d, "summary.json")))["results"]
        growth = list(csv.DictReader(open(os.path.join(d, "crack_growth.csv"))))
        path = list(csv.DictReader(open(os.path.join(d, "crack_path.csv"))))
    except (OSError, KeyError, ValueError):
        return None
    return summ, growth, path

def mts_kink(angle_deg):
    r = math.tan(math.radians(angle_deg))  # K_II / K_I
    return math.degrees(2 * math.atan((1 - math.sqrt(1 + 8 * r * r)) / (4 * r)))

def slope(growth, lo, hi):
    pts = [(float(g["cycles"]), float(g["da_mm"])) for g in growth if lo <= float(g["da_mm"]) <= hi]
    if len(pts) < 3:
        return float("nan")
    mx = sum(p[0] for p in pts) / len(pts); my = sum(p[1] for p in pts) / len(pts)
    sxx = sum((p[0] - mx) ** 2 for p in pts)
    return sum((p[0] - mx) * (p[1] - my) for p in pts) / sxx if sxx > 0 else float("nan")

print(f"Scenes (perf/scenes.sh at {commit}; 2 threads, VTU series on)\n")
print("| scene | stop | steps | N at end | da [mm] | wall [s] | measured |")
print("|---|---|---|---|---|---|---|")
for s in scenes + ["constant_1.55", "constant_1.65"]:
    r = load(s)
    if r is None:
        if not s.startswith("constant"):
            print(f"| {s} | failed | | | | | see {out}/{s}.err |")
        continue
    summ, growth, path = r
    notes = []
    def note(k, v, text):
        rows.writerow([s, summ["stop_reason"], summ["steps"], summ["final_cycles"], summ["final_crack_extension_mm"],
                       summ["wall_s"], k, v])
        notes.append(text)
    if s.startswith("inclined_notch_"):
        ang = float(s.rsplit("_", 1)[1])
        tip = [p for p in path if p["crack"] == "1" and p["tip"] == "1"]
        x0, y0, l0 = float(tip[0]["x"]), float(tip[0]["y"]), float(tip[0]["length"])
        for grow in (1.0, 2.0):
            at = next((p for p in tip if float(p["length"]) - l0 >= grow), None)
            if at is None:
                continue
            d = math.degrees(math.atan2(float(at["y"]) - y0, float(at["x"]) - x0))
            note(f"direction_after_{grow:g}mm_deg", d, f"direction after {grow:g} mm {d:+.0f} deg (kink {d - ang:+.0f} deg)")
        k = mts_kink(ang)
        note("mts_kink_deg", k, f"MTS kink {k:+.1f} deg (direction {ang + k:+.1f} deg)")
    elif s == "centre_crack" or s == "offset_notches":
        last = path[-len([p for p in path if p["step"] == path[-1]["step"]]):]
        for p in last:
            note(f"tip_{p['crack']}_{p['tip']}", p["length"],
                 f"tip {p['crack']}.{p['tip']} at ({float(p['x']):.2f}, {float(p['y']):.2f}) mm, length {float(p['length']):.2f} mm")
    elif s == "notch_and_hole":
        ys = [float(p["y"]) for p in path]
        note("min_tip_y_mm", min(ys), f"tip y from {ys[0]:.2f} down to {min(ys):.2f} mm, ends at {ys[-1]:.2f} mm")
    if s.startswith("blocks_") or s.startswith("constant_"):
        v = slope(growth, 2.0, 1e9)
        note("dadN_mm_per_cycle", v, f"da/dN {v:.4e} mm/cycle (da >= 2 mm)")
    print(f"| {s} | {summ['stop_reason']} | {summ['steps']} | {summ['final_cycles']:.0f} | "
          f"{summ['final_crack_extension_mm']:.2f} | {summ['wall_s']:.1f} | {'; '.join(notes)} |")
PY
cat "$PERF_RESULTS/scenes.md"

#!/usr/bin/python3
"""The single edge notch of input/tall_edge_notch.toml against the Lake-Lindley integral.

usage: perf/lake_lindley.py DIR A_TO_MM

DIR holds perf/lake_lindley.sh's runs: pure_shear_LAMBDA (the paper's sheet, no fracture
energy), tall_no_gamma (the tall sheet without fracture energy, to A_TO_MM or beyond) and tall
(the tall sheet as it is, to fast fracture). The pure-shear rates (da/dN fitted over
da >= fatigue.fit_from) against G = H W(lambda) are the model's own law da/dN(G), interpolated
log-log. Lake-Lindley: G = 2 k W a with k = pi / sqrt(lambda) and W the incompressible uniaxial
neo-Hookean energy at lambda_bulk. Prints Markdown.
"""
import csv, json, math, os, sys


def load(d):
    s = json.load(open(os.path.join(d, "summary.json")))
    return s["scene"], s["results"], list(csv.DictReader(open(os.path.join(d, "crack_growth.csv"))))


def rate_law(root):
    law = []
    for d in sorted(os.listdir(root)):
        if d.startswith("pure_shear_") and os.path.isdir(os.path.join(root, d)):
            sc, res, _ = load(os.path.join(root, d))
            lam, mu = sc["loading"]["lambda_bulk"], sc["material"]["shear_modulus"]
            if res.get("dadN_mm_per_cycle"):
                law.append((0.5 * mu * (lam * lam + lam ** -2 - 2) * sc["geometry"]["height"],
                            res["dadN_mm_per_cycle"], lam))
    law.sort()
    if len(law) < 2:
        sys.exit(f"{root}: fewer than two pure-shear rates (pure_shear_*/summary.json)")

    def rate(G):
        k = min(max([0] + [i for i in range(len(law) - 1) if law[i][0] <= G]), len(law) - 2)
        (g0, r0, _), (g1, r1, _) = law[k], law[k + 1]
        t = (math.log(G) - math.log(g0)) / (math.log(g1) - math.log(g0))
        return math.exp(math.log(r0) + t * (math.log(r1) - math.log(r0)))
    return law, rate


def integral(rate, G, a1, a2, h=1e-3):
    n, a = 0.0, a1
    while a < a2:
        step = min(h, a2 - a)
        n += step / rate(G(a + step / 2))
        a += step
    return n


def cycles_at(rows, a0, a):
    """Cycles when the crack length first reaches a (linear between records)."""
    prev = None
    for x in rows:
        ax, n = a0 + float(x["da_mm"]), float(x["cycles"])
        if ax >= a:
            if prev is None or ax == prev[0]:
                return n
            return prev[1] + (n - prev[1]) * (a - prev[0]) / (ax - prev[0])
        prev = (ax, n)
    return None


def main(root, a_to):
    law, rate = rate_law(root)
    sc, _, rows = load(os.path.join(root, "tall_no_gamma"))
    lam, mu = sc["loading"]["lambda_bulk"], sc["material"]["shear_modulus"]
    a0, width = 1e3 * sc["geometry"]["notch_length"], 1e3 * sc["geometry"]["length"]
    delta = sc["peridynamics"]["horizon_factor"] * width / sc["geometry"]["nx"]
    W = 0.5 * mu * (lam * lam + 2 / lam - 3)
    k = math.pi / math.sqrt(lam)
    c = 2 * k * W * 1e-3  # J/m^2 per mm of crack
    print(f"Tall sheet {width:g} mm wide, notch a0 = {a0:g} mm, lambda {lam:g}: W = {W:.0f} J/m^3, k = {k:.3f}, "
          f"2 k W a = {c * a0:.1f} J/m^2 at the notch. The rate law: {len(law)} pure-shear runs, "
          + ", ".join(f"{r:.3g} mm/cycle at {g:.1f} J/m^2 (lambda {l:g})" for g, r, l in law) + ".")
    ctrl = os.path.join(root, "control_H20")
    if os.path.isdir(ctrl):
        csc, cres, _ = load(ctrl)
        cl, ch = csc["loading"]["lambda_bulk"], csc["geometry"]["height"]
        cg = 0.5 * csc["material"]["shear_modulus"] * (cl * cl + cl ** -2 - 2) * ch
        print(f"\nControl: a pure-shear sheet {1e3 * ch:g} mm high at H W = {cg:.1f} J/m^2 grows at "
              f"{cres['dadN_mm_per_cycle']:.3g} mm/cycle, {cres['dadN_mm_per_cycle'] / rate(cg):.3f} times the law's rate there.")
    print("\n## The sheet's G against 2 k W a (fatigue alone)\n")
    print("G per step is the energy released over at least 4 delta of growth, so it is compared with the")
    print("mean of 2 k W a over the same interval.\n")
    print("| run | crack length interval [mm] | a / width at its end | G of the run [J/m^2] | mean of 2 k W a [J/m^2] | ratio |")
    print("|---|---|---|---|---|---|")
    for name in ("tall_no_gamma", "tall"):
        recs = [(a0 + float(x["da_mm"]), x) for x in load(os.path.join(root, name))[2]]
        shown = -1.0
        for i, (a, x) in enumerate(recs):
            if not x["G_J_per_m2"] or a < shown + 0.4:
                continue
            ap = [r[0] for r in recs[:i] if a - r[0] >= 4 * delta - 1e-9][-1]
            g, gl = float(x["G_J_per_m2"]), c * (a + ap) / 2
            print(f"| {name} | {ap:.2f} - {a:.2f} | {a / width:.2f} | {g:.1f} | {gl:.1f} | {g / gl:.3f} |")
            shown = a
    n_run = cycles_at(rows, a0, a_to)
    n_ll = integral(rate, lambda a: c * a, a0, a_to)
    print(f"\n## Cycles from the notch to {a_to:g} mm (fatigue alone)\n")
    print("| Lake-Lindley integral with the pure-shear law | the tall sheet's run | run / integral |")
    print("|---|---|---|")
    print(f"| {n_ll:.0f} | {n_run:.0f} | {n_run / n_ll:.3f} |" if n_run else f"| {n_ll:.0f} | did not reach it | - |")
    sc, res, rows = load(os.path.join(root, "tall"))
    gamma = sc["material"]["fracture_energy"]
    a_c = gamma / c
    fast = [i for i, x in enumerate(rows) if res["stop_reason"] == "fast_fracture" and i == len(rows) - 1]
    onset = a0 + float(rows[fast[0] - 1]["da_mm"]) if fast else None
    n_f = res.get("cycles_to_failure")
    print(f"\n## With the fracture energy Gamma = {gamma:g} J/m^2\n")
    print("| quantity | Lake-Lindley | the run |")
    print("|---|---|---|")
    print(f"| critical length (G = Gamma; the run: crack length before the step that ran away) [mm] | {a_c:.2f} | "
          f"{'-' if onset is None else f'{onset:.2f}'} ({res['stop_reason']}; {a0 + res['final_crack_extension_mm']:.2f} when it stopped) |")
    print(f"| 2 k W a at that length [J/m^2] | {gamma:.1f} | {'-' if onset is None else f'{c * onset:.1f}'} |")
    print(f"| cycles to failure | {integral(rate, lambda a: c * a, a0, a_c):.0f} (to a_c) | "
          f"{'-' if n_f is None else f'{n_f:.0f}'} ({res.get('pop_ins', 0)} pop-ins on the way) |")
    if onset:
        print(f"| cycles to the run's critical length | {integral(rate, lambda a: c * a, a0, onset):.0f} | - |")


if __name__ == "__main__":
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    main(sys.argv[1], float(sys.argv[2]))

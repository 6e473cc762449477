#!/usr/bin/python3
"""Life of a single edge notch in a tall sheet against the Lake-Lindley integral.

usage: perf/lake_lindley.py LIFE_DIR EDGE_RUN_DIR

LIFE_DIR: perf/life.sh's runs of the paper's pure-shear sheet (lambda_*/summary.json): their
da/dN (fit over da >= fatigue.fit_from) against G = H W(lambda) is the model's own rate law,
interpolated log-log. EDGE_RUN_DIR: a run of input/tall_edge_notch.toml (summary.json,
crack_growth.csv). The integral N_f = int da / (da/dN)(G(a)) from the notch a0 to the critical
length a_c where G(a_c) = Gamma, with G = 2 k W a (k = pi / sqrt(lambda), W the incompressible
uniaxial neo-Hookean energy at lambda_bulk), and with the run's own G per step for comparison.
Prints one table (Markdown).
"""
import csv, json, math, os, sys

def main(life, run):
    law = []
    for d in sorted(os.listdir(life)):
        if not d.startswith("lambda_") or d.endswith(("_no_gamma", ".err")):
            continue
        try:
            r = json.load(open(os.path.join(life, d, "summary.json")))
        except OSError:
            continue
        lam, rate = r["scene"]["loading"]["lambda_bulk"], r["results"].get("dadN_mm_per_cycle")
        mu, H = r["scene"]["material"]["shear_modulus"], r["scene"]["geometry"]["height"]
        if rate:
            law.append((0.5 * mu * (lam * lam + lam ** -2 - 2) * H, rate))
    law.sort()
    if len(law) < 2:
        sys.exit(f"{life}: fewer than two pure-shear rates (lambda_*/summary.json)")
    def rate(G):
        if G <= law[0][0]:
            (g0, r0), (g1, r1) = law[0], law[1]
        elif G >= law[-1][0]:
            (g0, r0), (g1, r1) = law[-2], law[-1]
        else:
            k = max(i for i in range(len(law)) if law[i][0] <= G)
            (g0, r0), (g1, r1) = law[k], law[min(k + 1, len(law) - 1)]
        t = (math.log(G) - math.log(g0)) / (math.log(g1) - math.log(g0))
        return math.exp(math.log(r0) + t * (math.log(r1) - math.log(r0)))
    s = json.load(open(os.path.join(run, "summary.json")))
    sc, res = s["scene"], s["results"]
    lam, mu = sc["loading"]["lambda_bulk"], sc["material"]["shear_modulus"]
    gamma = sc["material"]["fracture_energy"]
    a0 = 1e3 * sc["geometry"]["notch_length"]
    W = 0.5 * mu * (lam * lam + 2 / lam - 3)
    k = math.pi / math.sqrt(lam)
    G_ll = lambda a: 2 * k * W * a * 1e-3  # a in mm -> J/m^2
    a_c = gamma / (2 * k * W * 1e-3)
    n_ll, a, da = 0.0, a0, 0.001
    while a < a_c:
        n_ll += da / rate(G_ll(a + da / 2))
        a += da
    rows = list(csv.DictReader(open(os.path.join(run, "crack_growth.csv"))))
    # the run's own G against crack length: the integral with it, over the steps that have one
    n_g, prev = 0.0, None
    for x in rows:
        g = x["G_J_per_m2"]
        a_run = a0 + float(x["da_mm"])
        if g and prev is not None and a_run > prev[0]:
            n_g += (a_run - prev[0]) / rate(0.5 * (float(g) + prev[1]))
        if g:
            if prev is None:
                a_first = a_run
            prev = (a_run, float(g))
    a_end = a0 + res["final_crack_extension_mm"]
    print("| quantity | Lake-Lindley (G = 2 k W a) | with the run's own G per step | the run |")
    print("|---|---|---|---|")
    print(f"| critical crack length a_c [mm] | {a_c:.2f} | - | {a_end:.2f} ({res['stop_reason']}) |")
    print(f"| cycles to failure | {n_ll:.0f} | {n_g:.0f} (a = {a_first:.2f} to {prev[0]:.2f} mm: G needs 4 delta of growth) | {res.get('cycles_to_failure') or res['final_cycles']:.0f} |")
    n_at = next(float(x["cycles"]) for x in rows if x["G_J_per_m2"])
    print(f"| cycles from a = {a_first:.2f} mm to failure | - | {n_g:.0f} | {(res.get('cycles_to_failure') or res['final_cycles']) - n_at:.0f} |")
    g_first = next(float(x["G_J_per_m2"]) for x in rows if x["G_J_per_m2"])
    print(f"| G at a = {a_first:.2f} mm [J/m^2] | {G_ll(a_first):.1f} | {g_first:.1f} | - |")
    print(f"\nG at the notch: Lake-Lindley {G_ll(a0):.1f} J/m^2; the rate law from {len(law)} pure-shear runs "
          f"(G {law[0][0]:.1f}-{law[-1][0]:.1f} J/m^2); W = {W:.0f} J/m^3, k = {k:.3f}, Gamma = {gamma:g} J/m^2")

if __name__ == "__main__":
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    main(sys.argv[1], sys.argv[2])

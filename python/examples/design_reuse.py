"""Make the FTC design once, then sweep the fault size with it (no recalibration per run)."""

import flatbed

sc = "assets/scenarios/quadrotor.toml"
d = flatbed.design(sc)
print(d)
for amp in [0.01, 0.03, 0.05, 0.08]:
    s = flatbed.run(sc, design=d, overrides={"faults[0].amplitude": amp}).summary
    est = s["fault_estimate"]
    print(f"θ bias {amp:.2f} rad: isolated {s['isolated']}, estimate {est and round(est['additive'], 4)}")

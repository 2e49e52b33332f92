"""One run of the default quadrotor scenario, its normalised residuals plotted with matplotlib.

    python python/examples/residual_plot.py [OUT.png]   # default residuals.png (needs matplotlib)
"""

import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

import flatbed

r = flatbed.run("assets/scenarios/quadrotor.toml")
ts, s = r.timeseries, r.summary
for name in s["residuals"]:
    plt.plot(ts["t_s"], ts[f"{name}_norm"], label=name)
plt.axhspan(-1, 1, color="0.9", label="threshold band")
plt.axvline(s["fault_onset_s"], color="k", ls="--", label="fault onset")
plt.xlabel("t [s]"), plt.ylabel("residual / threshold"), plt.legend(ncol=2)
plt.title(f"{s['scenario']}: isolated {s['isolated']} at {s['isolation_t_s']:.2f} s")
out = sys.argv[1] if len(sys.argv) > 1 else "residuals.png"
plt.savefig(out, dpi=120)
print(f"wrote {out}")

"""A small robustness campaign into pandas: false alarms and isolation per mismatch point.

    python python/examples/campaign_pandas.py   # needs pandas
"""

import tempfile
from pathlib import Path

import flatbed

CAMPAIGN = """
name = "mass-sweep"
seed = 3

[[plant]]
builtin = "three-tank"
mismatch = { az1 = [-0.1, 0.0, 0.1] }
noise_seeds = 2
faults = [{ target = "x1", kind = "additive", amplitude = 0.08, onset_s = 250.0 }]
"""

with tempfile.TemporaryDirectory() as d:
    f = Path(d) / "sweep.toml"
    f.write_text(CAMPAIGN)
    c = flatbed.campaign(f, Path(d) / "out", jobs=2)
    df = c.to_pandas()
    print(df.groupby(["fault_label", "mismatch_az1"])[["false_alarm", "detected", "correct"]].mean())
    for m in c.metrics:
        print(m["plant"], m["fidelity"], "fault-free:", m["fault_free"])

"""JW's og3 gait trial: medial and lateral knee contact forces over stance, genu against the
instrumented implant, with matplotlib.

    pip install ./python matplotlib
    python python/examples/plot_og3_forces.py [OUT.png]

Runs in a minute or so (the whole pipeline: kinematics, inverse dynamics, static optimisation).
The data directory is ``GENU_DATA`` (default: ``../shared/data`` beside the repository).
"""

# %% Setup
import os
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # write a file; drop this line in a notebook
import matplotlib.pyplot as plt
import numpy as np

import genu

data = Path(os.environ.get("GENU_DATA") or genu.data_dir())
trial = data / "gc4-jw" / "jw_ngait_og3.c3d"
implant_csv = data / "gc4-jw" / "jw_ngait_og3_knee_forces.csv"
out = Path(sys.argv[1]) if len(sys.argv) > 1 else Path("og3-forces.png")

# %% What is in the trial
summary = genu.inspect(trial)
print(f"{trial.name}: {summary['frame_count']} frames at {summary['point_rate_hz']} Hz, "
      f"{summary['plate_count']} force plates")

# %% Contact forces with the generic linear contact-point trajectory (lcp) and the SPP's
runs = {knee: genu.forces(trial, knee=knee) for knee in ("lcp", "spp")}
for knee, f in runs.items():
    solved = f["status"] == "solved"
    print(f"{knee}: {solved.sum()}/{len(solved)} stance frames solved, "
          f"peak medial {np.nanmax(f['medial_bw']):.2f} BW, lateral {np.nanmax(f['lateral_bw']):.2f} BW")

# %% Agreement with the implant (genu validate)
for knee in runs:
    a = genu.validate(trial, knee=knee)
    print(f"{knee}: RMSE medial {a['medial']['rmse_bw']:.2f} BW, lateral {a['lateral']['rmse_bw']:.2f} BW")

# %% The implant's measured forces over the same stance (for the plot only)
f = runs["lcp"]
start, end = f["time_s"][0], f["time_s"][-1]
measured = genu.implant(implant_csv)
t_implant = measured["time_s"]

# %% Plot
fig, axes = plt.subplots(1, 2, figsize=(10, 4), sharey=True)
for ax, side in zip(axes, ("medial", "lateral")):
    for knee, run in runs.items():
        ax.plot(run["stance_pct"], run[f"{side}_n"], label=f"genu {knee}")
    in_stance = (t_implant >= start) & (t_implant <= end)
    pct = (t_implant[in_stance] - start) / (end - start) * 100.0
    ax.plot(pct, measured[f"{side}_n"][in_stance], "k--", label="implant")
    ax.set_title(f"{side} compartment")
    ax.set_xlabel("stance (%)")
    ax.grid(alpha=0.3)
axes[0].set_ylabel("contact force (N)")
axes[1].legend()
fig.suptitle("JW og3: knee contact forces over stance")
fig.tight_layout()
fig.savefig(out, dpi=120)
print(f"-> {out}")

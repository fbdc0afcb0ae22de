"""A single contact in the lab

`ContactLab` drives one contact of the Tomas (2007) model along any path of the six degrees of
freedom, through the same compiled kernel the DEM engine calls.  Here a limestone contact is
loaded to 50 nN, unloaded to its pull-off point A and reloaded (Fig. 5's path), then sheared
tangentially through one symmetric cycle at that load.  The energy dissipated per cycle is
compared with its closed form.
"""
import matplotlib.pyplot as plt
import numpy as np

from adhesio import ContactLab, cycle, limestone, limits_at
from adhesio.contact.tomas import masing

m = limestone()
lim = limits_at(m, 50e-9)                       # pre-consolidation to F_N,U = 50 nN
h_U, h_A = lim["h_U"], lim["h_A"]
print(f"h_K,U = {h_U * 1e9:.3f} nm, h_K,A = {h_A * 1e9:.3f} nm, "
      f"F_H = {lim['F_H_nonlinear'] * 1e9:.2f} nN (Eq. 16)")

# normal: load to U, unload to A, reload to U (cycle() leaves out its first point: the path
# starts one step after h = 0)
lab = ContactLab(m)
res = lab.drive(h=cycle(0.0, h_U, h_A, h_U, n=300))
print(f"F_N at U = {res.F_N[299] * 1e9:.2f} nN, at A = {res.F_N[599] * 1e9:.2f} nN")
loop = res.dissipated["normal"][-1] - res.dissipated["normal"][299]
closed = (50e-9 - lim["F_A"]) * (h_U - h_A) / 5          # Eqs. 12, 14 integrated
print(f"normal loop U-A-U: {loop:.4e} J dissipated (closed form {closed:.4e} J)")

# tangential: at constant h_U, one symmetric cycle of +-1.2 delta_C,H
amp = 1.2 * lim["delta_C"]
delta = cycle(0.0, amp, -amp, amp, n=300)
res_t = lab.drive(h=np.full(delta.size, h_U), delta=delta)
e = res_t.dissipated["tangential"][-1] - res_t.dissipated["tangential"][299]
ref = masing.symmetric_loop_energy(masing.TANGENTIAL_LAW, lim["F_T_C"], lim["delta_C"], amp)
print(f"tangential cycle: {e:.4e} J dissipated (closed form {ref:.4e} J)")

fig, (a, b) = plt.subplots(1, 2, figsize=(9, 3.6), layout="constrained")
a.plot(res.h * 1e9, res.F_N * 1e9)
a.set_xlabel(r"$h_K$ (nm)")
a.set_ylabel(r"$F_N$ (nN)")
a.set_title("normal: load, unload, reload")
b.plot(delta * 1e9, res_t.F_T * 1e9)
b.set_xlabel(r"$\delta$ (nm)")
b.set_ylabel(r"$F_T$ (nN)")
b.set_title(r"tangential cycle at $F_N$ = 50 nN")
for ax in (a, b):
    ax.grid(True, color="0.9")
fig.savefig("contact_lab.png", dpi=100)

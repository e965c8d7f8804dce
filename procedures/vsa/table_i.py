"""The paper's Table I ("Experimental performance parameters of VSA-HD"), as data.

Source: M. G. Catalano, G. Grioli, F. Bonomo, R. Schiavi, A. Bicchi, "VSA-HD: From the
Enumeration Analysis to the Prototypical Implementation", Table I (tau_M 14 N m, sigma_M
8000 N m/rad, sigma-bar_M 200 N m/rad, sigma-dot 450 N m/(rad s), omega 3.2 rad/s). The
table gives no minimum stiffness and no settling time; those rows compare with nothing.
"""

from __future__ import annotations

TABLE_I_SOURCE = ("Catalano, Grioli, Bonomo, Schiavi, Bicchi: VSA-HD: From the Enumeration "
                  "Analysis to the Prototypical Implementation, Table I")
TABLE_I = {
    "tau_max": 14.0,
    "sigma_max": 8000.0,
    "sigma_max_unloaded": 200.0,
    "stiffness_velocity": 450.0,
    "omega_max": 3.2,
}
"""Table I by the datasheet's measurement names (units: models.vsa.DATASHEET_UNITS)."""
PAPER_SYMBOLS = {
    "tau_max": "tau_M", "sigma_max": "sigma_M", "sigma_max_unloaded": "sigma-bar_M",
    "sigma_min_unloaded": "sigma_min", "stiffness_velocity": "sigma-dot", "omega_max": "omega",
    "settling_time": "T_sigma",
}
"""The paper's symbol of each figure."""

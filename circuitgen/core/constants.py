"""Physical constants at the simulator's temperature.

ngspice computes thermal noise and junction voltages at its default
temperature, 27 °C (300.15 K); the budgets that are compared with it use
the same figures.

>>> round(KT4 * 1e21, 4)          # 4kT at 300.15 K, in zJ
16.5761
>>> round(VT * 1e3, 3)            # kT/q, in mV
25.865
"""

__all__ = ["BOLTZMANN", "Q_E", "T_SPICE_K", "KT4", "VT"]

#: Boltzmann constant, J/K (exact, SI 2019)
BOLTZMANN = 1.380649e-23
#: elementary charge, C (exact, SI 2019): the shot noise 2qI
Q_E = 1.602176634e-19
#: ngspice's default temperature, K (27 °C)
T_SPICE_K = 300.15
#: 4kT at ngspice's default temperature, J: a resistor's thermal noise is √(4kTR)
KT4 = 4 * BOLTZMANN * T_SPICE_K
#: thermal voltage kT/q at ngspice's default temperature, V
VT = BOLTZMANN * T_SPICE_K / Q_E

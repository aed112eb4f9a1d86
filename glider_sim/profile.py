"""Row layout of the water-column profile tables prof[k, i] that the kernel samples by depth.

The ocean readers (glider_sim.ocean) fill these tables and the engine's kernel reads them
(glider_sim.engine.dynamics, `profile_value`), so the layout lives below both, with glider_sim.config.
"""

# density kg/m^3, temperature degC, pressure Pa, current north and east m/s
PROF_RHO, PROF_TEMP, PROF_PRES, PROF_CN, PROF_CE = 0, 1, 2, 3, 4

"""Physics of the DEM's other contact laws: Hertz-Mindlin (hertz_mindlin), JKR adhesion (jkr)
and Luding's elasto-plastic adhesive spring (luding).  Their declarations for the engine are in
:mod:`adhesio.dem.laws`."""

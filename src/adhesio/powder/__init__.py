"""Powder tests in DEM: sample preparation, confined compression, the shear cell, yield loci.

From the six contact parameters of Tomas (2007) to what a powder engineer measures: yield
loci, the unconfined yield strength sigma_c(sigma_1) and the flow function ff_c (docs/powder.md).
"""

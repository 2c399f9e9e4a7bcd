"""Driving-area compliance (DAC): drivable-area raster, exact area, at-pose kernels."""

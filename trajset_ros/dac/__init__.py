"""Driving-area compliance (DAC, SPEC section 4): the one definition, used by node and builder.

A trajectory is compliant when all its 60 points, placed at the track's pose
(``placement``), lie in the drivable area: the union of the map's ``drivable_areas``
polygons, decided exactly (``exact``: a raster, ``raster``, whose cells near a polygon edge,
``boundary``, are decided per point by the polygons). A point off the map is off-road.
``DAC = (|T'| - n) / |T'|`` (the paper's DAC equation), n the non-compliant trajectories.
``reference`` holds the shapely containment and the per-point kernel the tests compare with.
"""

"""Pictures of cost rasters and routes, as PNG bytes (NumPy + Pillow; no HTTP here).

* :mod:`.ramp`    the colour ramp: GO, Maybe-GO shades, NO-GO, outside the raster
* :mod:`.frame`   what a picture shows (a map bbox on width x height pixels) and the
  worst-cell sampling of a raster onto it
* :mod:`.draw`    legend, markers, scale bar and caption with Pillow's ImageDraw
* :mod:`.preview` ``preview.png`` of a raster, its ETag
* :mod:`.route`   a least-cost route (and its way points) over the raster
"""

"""Operations: what each endpoint computes, without HTTP.

Each takes a raster, the request's points, one :class:`~service.ops.options.RouteOptions`
(how a least-cost path is sought) and one :class:`~service.ops.options.Limits` (what
one request may cost), and returns plain dicts (or bytes). Imports rasters and the
engine below it; never FastAPI or pydantic.
"""

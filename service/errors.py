"""Domain errors, each with a stable ``code``, and the one table of HTTP statuses.

Tree::

    CostRasterKitError
    ├── RasterNotFound        (LookupError)  raster_not_found
    ├── RasterLoadError       (ValueError)   raster_invalid
    ├── PointOutsideRaster    (ValueError)   point_outside_raster
    ├── EndpointNoGo          (ValueError)   endpoint_no_go
    ├── NoRoute               (ValueError)   no_route
    ├── InvalidInput          (ValueError)   validation_error
    ├── RequestTooLarge       (ValueError)   request_too_large
    │   └── CostDistanceTooLarge             cost_distance_too_large
    ├── BatchTooLarge         (ValueError)   batch_too_large
    ├── NoElevation           (ValueError)   no_elevation
    ├── SearchTooLarge        (ValueError)   search_too_large
    ├── Overloaded            (RuntimeError) overloaded        (carries retry_after_s)
    ├── RequestTimeout        (TimeoutError) timeout
    ├── Unauthorized          (PermissionError) unauthorized
    ├── AdminDisabled         (PermissionError) admin_disabled
    └── ReloadFailed          (RuntimeError) reload_failed

The engine and the registry raise these; ``service.api`` turns them into
``{"detail": ..., "code": ...}`` bodies with the status from :data:`HTTP_STATUS`.
"""

from __future__ import annotations


class CostRasterKitError(Exception):
    """Root of every error this service reports to a caller."""

    code = "error"

    def __init__(self, detail: str) -> None:
        super().__init__(detail)
        self.detail = detail


class RasterNotFound(CostRasterKitError, LookupError):
    code = "raster_not_found"


class RasterLoadError(CostRasterKitError, ValueError):
    code = "raster_invalid"


class PointOutsideRaster(CostRasterKitError, ValueError):
    code = "point_outside_raster"


class EndpointNoGo(CostRasterKitError, ValueError):
    code = "endpoint_no_go"


class NoRoute(CostRasterKitError, ValueError):
    code = "no_route"


class InvalidInput(CostRasterKitError, ValueError):
    code = "validation_error"


class RequestTooLarge(CostRasterKitError, ValueError):
    code = "request_too_large"


class CostDistanceTooLarge(RequestTooLarge):
    """A cost-distance / isochrone window past ``COSTRASTERKIT_COST_DISTANCE_MAX_CELLS``."""

    code = "cost_distance_too_large"


class BatchTooLarge(CostRasterKitError, ValueError):
    code = "batch_too_large"


class NoElevation(CostRasterKitError, ValueError):
    code = "no_elevation"


class SearchTooLarge(CostRasterKitError, ValueError):
    code = "search_too_large"


class Overloaded(CostRasterKitError, RuntimeError):
    code = "overloaded"

    def __init__(self, detail: str, retry_after_s: int = 1) -> None:
        super().__init__(detail)
        self.retry_after_s = retry_after_s


class RequestTimeout(CostRasterKitError, TimeoutError):
    code = "timeout"


class Unauthorized(CostRasterKitError, PermissionError):
    code = "unauthorized"


class AdminDisabled(CostRasterKitError, PermissionError):
    code = "admin_disabled"


class ReloadFailed(CostRasterKitError, RuntimeError):
    code = "reload_failed"


#: The only place HTTP status codes are chosen.
HTTP_STATUS: dict[str, int] = {
    RasterNotFound.code: 404,
    RasterLoadError.code: 500,
    PointOutsideRaster.code: 422,
    EndpointNoGo.code: 422,
    NoRoute.code: 422,
    InvalidInput.code: 422,
    RequestTooLarge.code: 413,
    BatchTooLarge.code: 413,
    CostDistanceTooLarge.code: 413,
    NoElevation.code: 422,
    SearchTooLarge.code: 422,
    Overloaded.code: 503,
    Unauthorized.code: 401,
    AdminDisabled.code: 403,
    ReloadFailed.code: 409,
    "not_ready": 503,
    RequestTimeout.code: 504,
    "not_found": 404,
    "method_not_allowed": 405,
    "internal_error": 500,
}


def http_status(code: str) -> int:
    """The HTTP status for an error code (500 for a code this table does not know)."""
    return HTTP_STATUS.get(code, 500)

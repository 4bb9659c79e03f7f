"""Domain errors, each with a stable ``code``, and the one table of HTTP statuses.

Tree::

    CostRasterKitError
    ├── RasterNotFound        (LookupError)  raster_not_found
    ├── RasterLoadError       (ValueError)   raster_invalid
    ├── PointOutsideRaster    (ValueError)   point_outside_raster
    ├── EndpointNoGo          (ValueError)   endpoint_no_go
    ├── NoRoute               (ValueError)   no_route
    ├── InvalidInput          (ValueError)   validation_error
    │   └── UnsupportedCombination           unsupported_combination
    ├── RequestTooLarge       (ValueError)   request_too_large
    │   └── CostDistanceTooLarge             cost_distance_too_large
    ├── BatchTooLarge         (ValueError)   batch_too_large
    ├── NoElevation           (ValueError)   no_elevation
    ├── InvalidObjective      (ValueError)   invalid_objective
    │   ├── UnknownLayer                     unknown_layer
    │   └── NoLayers                         no_layers
    ├── SearchTooLarge        (ValueError)   search_too_large
    ├── Overloaded            (RuntimeError) overloaded        (carries retry_after_s)
    ├── RequestTimeout        (TimeoutError) timeout
    ├── Unauthorized          (PermissionError) unauthorized
    ├── AdminDisabled         (PermissionError) admin_disabled
    ├── ReloadFailed          (RuntimeError) reload_failed
    ├── ScenarioNotFound      (LookupError)  scenario_not_found
    ├── ScenarioStale         (ValueError)   scenario_stale
    └── ScenarioLimit         (ValueError)   scenario_limit
        ├── TooManyObstacles                 too_many_obstacles
        ├── TooManyScenarios                 too_many_scenarios
        └── ObstacleTooLarge                 obstacle_too_large

The engine, the rasters and the operations raise these; ``service.api.errors`` turns
them into ``{"detail": ..., "code": ...}`` bodies with the HTTP status its one table,
keyed by class, gives. Nothing here knows HTTP.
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


class UnsupportedCombination(InvalidInput):
    """Options that each work alone but not together (the message names them)."""

    code = "unsupported_combination"


class RequestTooLarge(CostRasterKitError, ValueError):
    code = "request_too_large"


class CostDistanceTooLarge(RequestTooLarge):
    """A cost-distance / isochrone window past ``COSTRASTERKIT_COST_DISTANCE_MAX_CELLS``."""

    code = "cost_distance_too_large"


class BatchTooLarge(CostRasterKitError, ValueError):
    code = "batch_too_large"


class NoElevation(CostRasterKitError, ValueError):
    code = "no_elevation"


class InvalidObjective(CostRasterKitError, ValueError):
    """Objective weights that would make some step cost nothing or less."""

    code = "invalid_objective"


class UnknownLayer(InvalidObjective):
    """An objective term names a layer the raster's layer stack does not hold."""

    code = "unknown_layer"


class NoLayers(InvalidObjective):
    """Layer terms on a raster not composed from a layer stack."""

    code = "no_layers"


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


class ScenarioNotFound(CostRasterKitError, LookupError):
    code = "scenario_not_found"


class ScenarioStale(CostRasterKitError, ValueError):
    """The raster file changed since the scenario was put: its cells may not match."""

    code = "scenario_stale"


class ScenarioLimit(CostRasterKitError, ValueError):
    code = "scenario_limit"


class TooManyObstacles(ScenarioLimit):
    code = "too_many_obstacles"


class TooManyScenarios(ScenarioLimit):
    code = "too_many_scenarios"


class ObstacleTooLarge(ScenarioLimit):
    code = "obstacle_too_large"

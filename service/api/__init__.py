"""HTTP layer: routers and pydantic schemas; request -> service.queries -> response."""

"""Request and response bodies, one module per resource (pydantic; no logic beyond
turning a request's fields into the operations' options objects)."""

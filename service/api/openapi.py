"""The OpenAPI document, corrected to say what the service really answers.

FastAPI documents its own ``HTTPValidationError`` (a list) for 422; ours is the one
``{"detail", "code"}`` error body everywhere, so the document is rewritten to say so.
"""

from __future__ import annotations

from fastapi import FastAPI
from fastapi.openapi.utils import get_openapi

ERROR_REF = {"$ref": "#/components/schemas/ErrorBody"}
ERROR_SCHEMA = {
    "title": "ErrorBody",
    "type": "object",
    "required": ["detail", "code"],
    "properties": {
        "detail": {
            "type": "string",
            "title": "Detail",
            "description": "what was wrong, with the offending value",
        },
        "code": {
            "type": "string",
            "title": "Code",
            "description": "stable machine-readable error code",
        },
    },
}


def _error_response(description: str) -> dict:
    return {"description": description, "content": {"application/json": {"schema": ERROR_REF}}}


def install(app: FastAPI, token_required: bool) -> None:
    """Replace ``app.openapi`` with a version whose error responses are ours."""

    def openapi() -> dict:
        if app.openapi_schema:
            return app.openapi_schema
        doc = get_openapi(
            title=app.title, version=app.version, description=app.description, routes=app.routes
        )
        schemas = doc.setdefault("components", {}).setdefault("schemas", {})
        schemas.pop("HTTPValidationError", None)
        schemas.pop("ValidationError", None)
        schemas["ErrorBody"] = ERROR_SCHEMA
        if token_required:  # lets the /docs page's "Authorize" button send the token
            doc["components"]["securitySchemes"] = {
                "bearer": {
                    "type": "http",
                    "scheme": "bearer",
                    "description": "the service's COSTRASTERKIT_TOKEN",
                }
            }
        for path, item in doc.get("paths", {}).items():
            for operation in item.values():
                responses = operation.setdefault("responses", {})
                if "422" in responses:
                    responses["422"] = _error_response(
                        responses["422"].get("description", "validation_error")
                    )
                if token_required and path != "/healthz":
                    responses.setdefault("401", _error_response("unauthorized"))
                    operation["security"] = [{"bearer": []}]
        app.openapi_schema = doc
        return doc

    app.openapi = openapi  # type: ignore[method-assign]

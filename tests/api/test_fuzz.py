"""Fuzzing with schemathesis against the service's own OpenAPI document, on a real uvicorn.

Every operation, valid and invalid inputs, real raster names and random ones: no 5xx,
every response matching its documented schema, every 4xx in the one error shape.
"""

from __future__ import annotations

import os

import pytest
import schemathesis
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from schemathesis import GenerationMode
from schemathesis.specs.openapi.checks import positive_data_acceptance

from service.api.app import create_app
from service.config import Settings

SCHEMA = schemathesis.openapi.from_dict(create_app(Settings(warm_kernels=False)).openapi())
NAMES = ["corridor", "walled", "diagonal", "oblong", "tagged"]
#: CI-size: a few thousand cases; locally a quicker pass (set FUZZ_EXAMPLES to change).
EXAMPLES = int(os.environ.get("FUZZ_EXAMPLES", 3000 if os.environ.get("CI") else 500))

CASES = st.one_of(
    *[SCHEMA.as_strategy(GenerationMode.POSITIVE, path_parameters={"name": n}) for n in NAMES],
    SCHEMA.as_strategy(GenerationMode.NEGATIVE, path_parameters={"name": "corridor"}),
    SCHEMA.as_strategy(GenerationMode.POSITIVE),
    SCHEMA.as_strategy(GenerationMode.NEGATIVE),
)


@pytest.mark.slow
@settings(
    max_examples=EXAMPLES, deadline=None, database=None, suppress_health_check=list(HealthCheck)
)
@given(case=CASES)
def test_fuzz_every_operation(server, case):
    response = case.call(base_url=server.url, timeout=60)
    assert response.status_code < 500, (case.method, case.formatted_path, response.text)
    # A schema-valid point can still lie outside the raster or in NO-GO: those 422s are
    # the contract, so the check that all schema-valid data is accepted does not apply.
    case.validate_response(response, excluded_checks=[positive_data_acceptance])
    if 400 <= response.status_code < 500:
        body = response.json()
        assert set(body) == {"detail", "code"}, body
        assert isinstance(body["detail"], str) and body["detail"]
        assert "Traceback" not in response.text

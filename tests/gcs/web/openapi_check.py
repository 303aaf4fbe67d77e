"""Requests and responses checked against the console's shipped OpenAPI document:
``check`` with openapi-core (path, status and body), ``check_schema`` for one of its schemas
(the WebSocket messages)."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from openapi_core import OpenAPI
from openapi_core.datatypes import RequestParameters
from openapi_schema_validator import OAS31Validator
from referencing import Registry, Resource
from referencing.jsonschema import DRAFT202012
from werkzeug.datastructures import Headers, ImmutableMultiDict

from gcs.web import openapi_document

__all__ = ["check", "check_schema"]

SPEC = OpenAPI.from_dict(openapi_document())


@dataclass
class _Req:
    host_url: str
    path: str
    method: str
    parameters: RequestParameters
    content_type: str = "application/json"
    body: bytes | None = None


@dataclass
class _Resp:
    status_code: int
    content_type: str
    data: bytes
    headers: Headers = field(default_factory=Headers)


def check(
    base: str,
    method: str,
    path: str,
    status: int,
    content_type: str,
    data: bytes,
    *,
    query: Mapping[str, str] | None = None,
    body: bytes | None = None,
) -> None:
    """Raise unless the request and its response are what the OpenAPI document says."""
    params = RequestParameters(query=ImmutableMultiDict(dict(query or {})), header=Headers())
    req = _Req(base, path, method.lower(), params, body=body)
    SPEC.validate_response(req, _Resp(status, content_type.split(";")[0], data))


def check_schema(name: str, value: object) -> None:
    """Raise unless ``value`` is a valid ``components.schemas.{name}`` of the document."""
    doc = Resource(contents=openapi_document(), specification=DRAFT202012)
    registry: Registry[Any] = Registry().with_resource("urn:console", doc)
    ref = {"$ref": f"urn:console#/components/schemas/{name}"}
    OAS31Validator(ref, registry=registry).validate(value)

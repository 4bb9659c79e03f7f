"""Rasters in S3-compatible object storage: ``s3://bucket/prefix`` as the raster folder.

GDAL reads the files (``/vsis3/bucket/key``), with the windowed reads of
:mod:`.lazy` for large tiled ones: only the byte ranges of the tiles a search needs
travel. The standard ``AWS_*`` variables configure both GDAL and the one request made
here, the listing of the folder (S3 ``ListObjectsV2``, signed with AWS Signature
Version 4 from the standard library: no SDK to install):

* ``AWS_ACCESS_KEY_ID``, ``AWS_SECRET_ACCESS_KEY``, optional ``AWS_SESSION_TOKEN``, or
  ``AWS_NO_SIGN_REQUEST=YES`` for a public bucket;
* ``AWS_REGION`` (or ``AWS_DEFAULT_REGION``; default ``us-east-1``);
* another server than AWS: ``AWS_ENDPOINT_URL=http://host:port`` (or GDAL's own
  ``AWS_S3_ENDPOINT=host:port`` with ``AWS_HTTPS=NO``), usually with
  ``AWS_VIRTUAL_HOSTING=FALSE`` (path-style ``host/bucket/key``).
"""

from __future__ import annotations

import datetime
import hashlib
import hmac
import os
import urllib.error
import urllib.parse
import urllib.request
from pathlib import PurePosixPath
from xml.etree import ElementTree

from service.errors import RasterLoadError

SCHEME = "s3://"
_NS = "{http://s3.amazonaws.com/doc/2006-03-01/}"


def s3_location(location) -> tuple[str, str] | None:
    """``(bucket, prefix)`` of an ``s3://bucket/prefix`` location, else None.

    ``location`` may have been through ``pathlib.Path`` (settings and the CLI take a
    path), which folds ``s3://`` to ``s3:/``: both are understood.
    """
    text = str(location)
    if text.startswith(SCHEME):
        rest = text[len(SCHEME) :]
    elif text.startswith("s3:/"):
        rest = text[len("s3:/") :]
    else:
        return None
    bucket, _, prefix = rest.partition("/")
    prefix = prefix.strip("/")
    return bucket, (prefix + "/" if prefix else "")


def vsi_path(bucket: str, key: str) -> PurePosixPath:
    """The GDAL path of an object."""
    return PurePosixPath(f"/vsis3/{bucket}/{key}")


def configure_gdal() -> None:
    """Derive GDAL's endpoint options from ``AWS_ENDPOINT_URL`` when GDAL's own
    (``AWS_S3_ENDPOINT``, ``AWS_HTTPS``) are not set: GDAL reads its options from the
    environment, so they are set there, for every later open in this process."""
    url = os.environ.get("AWS_ENDPOINT_URL_S3") or os.environ.get("AWS_ENDPOINT_URL")
    if url and "AWS_S3_ENDPOINT" not in os.environ:
        parts = urllib.parse.urlsplit(url)
        os.environ["AWS_S3_ENDPOINT"] = parts.netloc + parts.path.rstrip("/")
        os.environ.setdefault("AWS_HTTPS", "NO" if parts.scheme == "http" else "YES")
    # GDAL otherwise lists the "directory" of every file it opens.
    os.environ.setdefault("GDAL_DISABLE_READDIR_ON_OPEN", "EMPTY_DIR")


def list_keys(bucket: str, prefix: str, suffix: str = ".tif") -> list[str]:
    """Keys right under ``prefix`` (not in deeper "folders") that end in ``suffix``.

    Raises
    ------
    RasterLoadError
        If the server refuses or cannot be reached (its message is kept).
    """
    keys: list[str] = []
    token = None
    while True:
        query = {"list-type": "2", "prefix": prefix, "delimiter": "/"}
        if token:
            query["continuation-token"] = token
        root = ElementTree.fromstring(_get(bucket, query))
        for item in root.iter(f"{_NS}Contents"):
            key = item.findtext(f"{_NS}Key") or ""
            if key.endswith(suffix):
                keys.append(key)
        token = root.findtext(f"{_NS}NextContinuationToken")
        if root.findtext(f"{_NS}IsTruncated") != "true" or not token:
            return sorted(keys)


def _endpoint() -> tuple[str, str, bool]:
    """``(scheme, host[:port], path-style)`` of the S3 server the variables name."""
    url = os.environ.get("AWS_ENDPOINT_URL_S3") or os.environ.get("AWS_ENDPOINT_URL")
    if url:
        parts = urllib.parse.urlsplit(url)
        scheme, host = parts.scheme, parts.netloc
    elif os.environ.get("AWS_S3_ENDPOINT"):
        https = os.environ.get("AWS_HTTPS", "YES").upper() not in ("NO", "FALSE", "OFF", "0")
        scheme, host = ("https" if https else "http"), os.environ["AWS_S3_ENDPOINT"]
    else:
        scheme, host = "https", f"s3.{_region()}.amazonaws.com"
    virtual = os.environ.get("AWS_VIRTUAL_HOSTING", "TRUE").upper() in ("TRUE", "YES", "ON", "1")
    return scheme, host, not virtual


def _region() -> str:
    return os.environ.get("AWS_REGION") or os.environ.get("AWS_DEFAULT_REGION") or "us-east-1"


def _get(bucket: str, query: dict[str, str]) -> bytes:
    scheme, host, path_style = _endpoint()
    if not path_style:
        host = f"{bucket}.{host}"
    path = f"/{bucket}" if path_style else "/"
    canonical_query = "&".join(f"{_quote(k)}={_quote(v)}" for k, v in sorted(query.items()))
    headers = _signed_headers("GET", host, path, canonical_query)
    url = f"{scheme}://{host}{path}?{canonical_query}"
    try:
        with urllib.request.urlopen(urllib.request.Request(url, headers=headers), timeout=30) as r:
            return r.read()
    except urllib.error.HTTPError as exc:
        detail = exc.read().decode("utf-8", "replace")[:300]
        raise RasterLoadError(
            f"raster folder s3://{bucket}/{query['prefix']}: listing refused "
            f"(HTTP {exc.code}): {detail}"
        ) from None
    except (urllib.error.URLError, OSError) as exc:
        raise RasterLoadError(
            f"raster folder s3://{bucket}/{query['prefix']}: {url} cannot be reached ({exc}); "
            "check AWS_ENDPOINT_URL or AWS_S3_ENDPOINT"
        ) from None


def _quote(text: str) -> str:
    return urllib.parse.quote(text, safe="-_.~")


def _signed_headers(method: str, host: str, path: str, query: str) -> dict[str, str]:
    """Headers of a request signed with AWS Signature Version 4 (unsigned when asked)."""
    headers = {"host": host, "x-amz-content-sha256": hashlib.sha256(b"").hexdigest()}
    if os.environ.get("AWS_NO_SIGN_REQUEST", "").upper() in ("YES", "TRUE", "ON", "1"):
        return headers
    key_id = os.environ.get("AWS_ACCESS_KEY_ID")
    secret = os.environ.get("AWS_SECRET_ACCESS_KEY")
    if not key_id or not secret:
        raise RasterLoadError(
            "an s3:// raster folder needs AWS_ACCESS_KEY_ID and AWS_SECRET_ACCESS_KEY "
            "(or AWS_NO_SIGN_REQUEST=YES for a public bucket)"
        )
    now = datetime.datetime.now(datetime.timezone.utc)
    stamp, day = now.strftime("%Y%m%dT%H%M%SZ"), now.strftime("%Y%m%d")
    headers["x-amz-date"] = stamp
    if os.environ.get("AWS_SESSION_TOKEN"):
        headers["x-amz-security-token"] = os.environ["AWS_SESSION_TOKEN"]
    names = sorted(headers)
    canonical = "\n".join(
        [
            method,
            path,
            query,
            "".join(f"{n}:{headers[n]}\n" for n in names),
            ";".join(names),
            headers["x-amz-content-sha256"],
        ]
    )
    scope = f"{day}/{_region()}/s3/aws4_request"
    to_sign = "\n".join(
        ["AWS4-HMAC-SHA256", stamp, scope, hashlib.sha256(canonical.encode()).hexdigest()]
    )
    signing = f"AWS4{secret}".encode()
    for part in (day, _region(), "s3", "aws4_request"):
        signing = hmac.new(signing, part.encode(), hashlib.sha256).digest()
    signature = hmac.new(signing, to_sign.encode(), hashlib.sha256).hexdigest()
    headers["authorization"] = (
        f"AWS4-HMAC-SHA256 Credential={key_id}/{scope}, SignedHeaders={';'.join(names)}, "
        f"Signature={signature}"
    )
    return headers

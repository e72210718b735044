"""roc-validator on a crate, offline: its RO-Crate 1.1 checks fetch the JSON-LD context, so the
context (ro-crate-1.1-context.jsonld beside this module, CC0, as ro-crate-py 0.11 ships it) is put in a
private HTTP cache first and the validator runs in its offline mode, reading only that cache."""

from __future__ import annotations

import io
import tempfile
from pathlib import Path

CONTEXT_URL = "https://w3id.org/ro/crate/1.1/context"
CONTEXT_FILE = Path(__file__).resolve().parent / "ro-crate-1.1-context.jsonld"
PROFILE = "provenance-run-crate-0.5"  # the strictest: it includes Workflow Run Crate's checks


def _preload(cache: Path) -> None:
    import requests
    import urllib3
    from rocrate_validator.utils.http import HttpRequester

    body = CONTEXT_FILE.read_bytes()
    requester = HttpRequester.initialize_cache(cache_path=str(cache), offline=False)
    request = requests.Request("GET", CONTEXT_URL,
                               headers={"Accept": "application/ld+json, application/json"}).prepare()
    raw = urllib3.HTTPResponse(body=io.BytesIO(body), headers={"Content-Type": "application/ld+json"},
                               status=200, preload_content=False, request_url=CONTEXT_URL)
    response = requests.adapters.HTTPAdapter().build_response(request, raw)
    response._content = body
    requester.session.cache.save_response(response)


def validate_crate(path, profile: str = PROFILE, severity: str = "REQUIRED") -> list[str]:
    """The issues roc-validator finds in a crate (a zip or a folder) against `profile` at
    `severity`, one line each: '<check id>: <message>'; [] when it conforms."""
    from rocrate_validator import models, services

    with tempfile.TemporaryDirectory() as tmp:
        cache = Path(tmp) / "http-cache"
        _preload(cache)
        settings = services.ValidationSettings(
            rocrate_uri=str(Path(path).resolve()), profile_identifier=profile,
            requirement_severity=models.Severity[severity], offline=True, cache_path=cache)
        result = services.validate(settings)
        return [f"{issue.check.identifier if issue.check else '?'}: {issue.message}" for issue in result.get_issues()]

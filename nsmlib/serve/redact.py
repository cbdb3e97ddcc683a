"""Keeping the class token out of the kernels' environments and out of the server's log.

Where it leaks in voila 0.5.13 and jupyter_server 2:

- ``VoilaHandler.get_generator`` (``voila/handler.py``) puts ``VOILA_REQUEST_URL`` (the full
  URL, ``?token=...`` included), ``QUERY_STRING`` and ``SCRIPT_NAME`` into the environment of
  the kernel it starts, and hands ``VOILA_REQUEST_URL`` to the pool
  (``VoilaKernelManager.fill_if_needed`` in ``voila/voila_kernel_manager.py``), so every
  kernel preheated after the first visit inherits it; the request info of a preheated kernel
  goes to it over ``RequestInfoSocketHandler.send_updates``;
- ``make serve TOKEN=...`` exports ``TOKEN`` (and ``MAKEFLAGS``) to voila's environment, which
  every kernel inherits;
- tornado's default ``log_request`` writes every request's URI, ``?token=...`` included, and
  ``log_exception`` the whole request.
"""

from __future__ import annotations

import logging
import re
from collections.abc import Mapping, MutableMapping
from typing import Any

#: what stands in for a secret
REDACTED = "[secret]"

#: a URL parameter whose name holds "token" (``token=``, ``_token=``...), up to its end
_TOKEN_PARAM = re.compile(r"(?i)((?:^|[?&;\s/])[\w.-]*token=)[^&;#\s\"'<>]*")

#: the secrets this process knows (the class token), redacted wherever they appear
_SECRETS: set[str] = set()


def remember_secret(secret: str) -> None:
    """Redact ``secret`` (the class token) from now on, wherever :func:`scrub` looks."""
    if secret:
        _SECRETS.add(secret)


def scrub(text: str) -> str:
    """``text`` without any ``token=...`` parameter value or known secret."""
    if not isinstance(text, str) or not text:
        return text
    text = _TOKEN_PARAM.sub(rf"\1{REDACTED}", text)
    for secret in _SECRETS:
        if secret in text:
            text = text.replace(secret, REDACTED)
    return text


def scrub_env(env: MutableMapping[str, str] | None) -> MutableMapping[str, str] | None:
    """Scrub a kernel's environment in place (and return it): variables that hold only a
    secret (``TOKEN``) go, the others (``VOILA_REQUEST_URL``, ``QUERY_STRING``,
    ``MAKEFLAGS``...) lose it."""
    if env is None:
        return None
    for key in list(env):
        value = env[key]
        if not isinstance(value, str):
            continue
        if value in _SECRETS or key in ("NSM_TOKEN",):
            del env[key]
            continue
        clean = scrub(value)
        if clean != value:
            env[key] = clean
    return env


def scrub_mapping(payload: Any) -> Any:
    """A copy of ``payload`` (a dict of strings, as voila's request info) scrubbed."""
    if isinstance(payload, Mapping):
        return {k: scrub_mapping(v) for k, v in payload.items()}
    if isinstance(payload, str):
        return scrub(payload)
    return payload


class ScrubFilter(logging.Filter):
    """A logging filter that scrubs each record's message (its arguments merged in)."""

    def filter(self, record: logging.LogRecord) -> bool:
        try:
            message = record.getMessage()
        except Exception:  # a malformed record: leave it to the handler
            return True
        clean = scrub(message)
        if clean != message:
            record.msg, record.args = clean, ()
        return True


_FILTER = ScrubFilter()
#: the loggers that write URIs or requests: tornado's and the apps'
LOGGERS = ("tornado.access", "tornado.application", "tornado.general", "Voila", "ServerApp")


def install_log_scrubber() -> None:
    """Add :class:`ScrubFilter` to the loggers of :data:`LOGGERS` and to every handler of the
    root logger and of those loggers (a handler's filter sees the records of child loggers
    too); idempotent."""
    loggers = [logging.getLogger(), *(logging.getLogger(name) for name in LOGGERS)]
    for logger in loggers:
        if _FILTER not in logger.filters:
            logger.addFilter(_FILTER)
        for handler in logger.handlers:
            if _FILTER not in handler.filters:
                handler.addFilter(_FILTER)


def log_request(handler: Any) -> None:
    """Tornado's ``log_function``: its default access line, the URI scrubbed."""
    from tornado.log import access_log

    status = handler.get_status()
    if status < 400:
        log_method = access_log.info
    elif status < 500:
        log_method = access_log.warning
    else:
        log_method = access_log.error
    request = handler.request
    log_method(
        "%d %s %s (%s) %.2fms",
        status,
        request.method,
        scrub(request.uri),
        request.remote_ip,
        1000.0 * request.request_time(),
    )


def install_request_info_scrubber() -> None:
    """Scrub the request info voila sends a preheated kernel (its ``QUERY_STRING``...);
    idempotent."""
    from voila.request_info_handler import RequestInfoSocketHandler

    if getattr(RequestInfoSocketHandler, "_nsm_scrubbed", False):
        return
    plain = RequestInfoSocketHandler.send_updates.__func__

    def send_updates(cls, msg):  # noqa: ANN001, ANN202
        msg = dict(msg)
        msg["payload"] = scrub_mapping(msg.get("payload", {}))
        return plain(cls, msg)

    RequestInfoSocketHandler.send_updates = classmethod(send_updates)
    RequestInfoSocketHandler._nsm_scrubbed = True

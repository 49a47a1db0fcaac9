"""Redis clients for the queue: explicit timeouts and retries, and URLs safe to print."""

from __future__ import annotations

from typing import Final
from urllib.parse import urlsplit, urlunsplit

from redis.asyncio import Redis
from redis.asyncio.retry import Retry
from redis.backoff import NoBackoff
from redis.exceptions import ConnectionError as RedisConnectionError
from redis.exceptions import TimeoutError as RedisTimeoutError

# Blocking reads (XREADGROUP BLOCK, BLMPOP) never block longer than this, so a socket timeout
# above it only fires when Redis or the network is really gone.
MAX_BLOCK_S: Final = 5.0
SOCKET_TIMEOUT_S: Final = MAX_BLOCK_S + 5.0
CONNECT_TIMEOUT_S: Final = 0.5


def connect(url: str, *, connect_timeout_s: float = CONNECT_TIMEOUT_S) -> Redis:
    """A client for redis://, rediss:// (TLS) or unix:// URLs, with user and password if given.

    One immediate retry lets a pooled connection that died with a restarted Redis be replaced
    without failing the command; more retries with backoff (redis-py's default) would turn
    "Redis is down" into seconds of waiting before the planner can answer 503.
    """
    return Redis.from_url(
        url,
        socket_timeout=SOCKET_TIMEOUT_S,
        socket_connect_timeout=connect_timeout_s,
        retry=Retry(NoBackoff(), 1, supported_errors=(RedisConnectionError, RedisTimeoutError)),
        health_check_interval=30,
        decode_responses=False,
    )


def redact_url(url: str) -> str:
    """The URL without its password, for logs and error messages."""
    parts = urlsplit(url)
    if parts.password is None:
        return url
    user = parts.username or ""
    host = parts.hostname or ""
    if parts.port is not None:
        host = f"{host}:{parts.port}"
    netloc = f"{user}:***@{host}"
    return urlunsplit((parts.scheme, netloc, parts.path, parts.query, parts.fragment))

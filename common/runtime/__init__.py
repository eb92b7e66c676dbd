"""What every Zenoh service process shares: config builder, latest-only inbox, rate-limited logs,
and the ``ServiceRuntime`` that owns the session, liveliness token, info queryable and signals.

The services' logic never imports this package: it lives in pure step functions
(``services/<svc>/step_payload.py``) that the thin runners (``services/<svc>/service.py``) call.
"""

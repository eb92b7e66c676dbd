"""Security of a deployment that leaves the loopback: a private CA, per-role certificates and
passwords (``python -m common.security init``), and the Zenoh access-control policy by role.

Roles (``roles.py``): ``router`` (the TLS server), ``robot`` (detector, orientation, camera and
people sources), ``grouper`` (the laptop grouper) and ``viewer`` (read-only: groups, info, stats,
liveliness). Every client proves its role twice, with a certificate of the private CA (mutual TLS)
and with a password (Zenoh user/password authentication); the router's policy (``policy.py``) then
allows each role only the messages it needs. Nothing here is used on the loopback-only default.
"""

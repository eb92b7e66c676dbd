"""Create every role's folder of one deployment (see roles.py for the layout)."""

from __future__ import annotations

import secrets
from pathlib import Path

from common.security.certificates import CertificateAuthority, write_private, write_public
from common.security.roles import (
    CA_FILE,
    CERT_FILE,
    CLIENT_ROLES,
    CREDENTIALS_FILE,
    KEY_FILE,
    ROUTER,
    USRPWD_FILE,
)

ROUTER_COMMON_NAME = "growl-router"
ALWAYS_HOSTS = ("localhost", "127.0.0.1")  # local clients of the router (robot services) dial these


def new_password() -> str:
    """32 random URL-safe characters (never ':', which separates user and password)."""
    return secrets.token_urlsafe(24)


def create_deployment(out: Path, hosts: tuple[str, ...], force: bool = False, days: int = 825) -> dict[str, Path]:
    """Write the CA and the router, robot, grouper and viewer folders under ``out``; ``hosts`` are
    the router's host names and IP addresses clients dial. Refuses to replace an existing CA unless
    ``force`` (a new CA invalidates every folder already copied to a host). Returns role -> folder."""
    out = Path(out).expanduser()
    if (out / "ca" / CA_FILE).exists() and not force:
        raise FileExistsError(f"{out}/ca already holds a CA; pass --force to replace it (every role folder then changes)")
    for host in hosts:
        if not host or (any(c in host for c in " /,:") and not _is_ipv6(host)):
            raise ValueError(f"--hosts: {host!r} is not a host name or IP address")
    ca = CertificateAuthority.create(days=max(days, 3650))
    write_public(out / "ca" / CA_FILE, ca.cert_pem)
    write_private(out / "ca" / "ca.key", ca.key_pem)
    folders = {"ca": out / "ca"}

    all_hosts = tuple(dict.fromkeys((*ALWAYS_HOSTS, *hosts)))
    router = ca.issue(ROUTER_COMMON_NAME, all_hosts, server=True, days=days)
    dictionary = []
    for role in CLIENT_ROLES:
        folder = out / role
        issued = ca.issue(role, (role,), days=days)
        password = new_password()
        write_public(folder / CA_FILE, ca.cert_pem)
        write_public(folder / CERT_FILE, issued.cert_pem)
        write_private(folder / KEY_FILE, issued.key_pem)
        write_private(folder / CREDENTIALS_FILE, f"{role}:{password}\n".encode())
        dictionary.append(f"{role}:{password}\n")
        folders[role] = folder
    folder = out / ROUTER
    write_public(folder / CA_FILE, ca.cert_pem)
    write_public(folder / CERT_FILE, router.cert_pem)
    write_private(folder / KEY_FILE, router.key_pem)
    write_private(folder / USRPWD_FILE, "".join(dictionary).encode())
    folders[ROUTER] = folder
    return folders


def _is_ipv6(host: str) -> bool:
    import ipaddress

    try:
        return ipaddress.ip_address(host).version == 6
    except ValueError:
        return False

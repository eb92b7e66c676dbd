"""The roles of a secure deployment and the files of one role's folder.

``python -m common.security init --out DIR`` writes one folder per role under ``DIR``; each folder
is everything one host needs for that role and nothing more (the CA's private key stays in
``DIR/ca``)::

    DIR/ca/       ca.pem, ca.key                 keep on the admin machine; signs new certificates
    DIR/router/   ca.pem, cert.pem, key.pem, usrpwd   the router's server certificate, every role's password
    DIR/robot/    ca.pem, cert.pem, key.pem, credentials
    DIR/grouper/  ...                             the laptop grouper
    DIR/viewer/   ...                             read-only tools (query, health, watch)

``credentials`` is one ``user:password`` line; ``usrpwd`` is Zenoh's user/password dictionary (one
such line per client role). Private keys and password files are written with mode 0600.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

ROUTER = "router"
ROBOT = "robot"
GROUPER = "grouper"
VIEWER = "viewer"
CLIENT_ROLES = (ROBOT, GROUPER, VIEWER)

CA_FILE = "ca.pem"
CERT_FILE = "cert.pem"
KEY_FILE = "key.pem"
CREDENTIALS_FILE = "credentials"
USRPWD_FILE = "usrpwd"


class SecurityError(ValueError):
    """A role folder is missing a file or holds a malformed one; the message names which."""


@dataclass(frozen=True)
class RoleFolder:
    """One role's folder, checked: the paths Zenoh needs and, for a client, its user and password."""

    path: Path
    role: str
    user: str | None
    password: str | None

    @property
    def ca(self) -> Path:
        return self.path / CA_FILE

    @property
    def cert(self) -> Path:
        return self.path / CERT_FILE

    @property
    def key(self) -> Path:
        return self.path / KEY_FILE

    @property
    def usrpwd(self) -> Path:
        return self.path / USRPWD_FILE

    @property
    def is_router(self) -> bool:
        return self.role == ROUTER


def read_credentials(path: Path) -> tuple[str, str]:
    """``(user, password)`` from a one-line ``user:password`` file."""
    try:
        text = path.read_text().strip()
    except OSError as exc:
        raise SecurityError(f"cannot read the credentials file {path}: {exc.strerror}") from None
    user, sep, password = text.partition(":")
    if not sep or not user or not password or "\n" in text:
        raise SecurityError(f"{path}: expected one line 'user:password'")
    return user, password


def load_role_folder(path: str | Path) -> RoleFolder:
    """Check a folder written by ``python -m common.security init`` and say what it is for: a router
    folder has ``usrpwd``, a client folder ``credentials``."""
    folder = Path(path).expanduser()
    if not folder.is_dir():
        raise SecurityError(f"security folder {folder} does not exist (create it with: python -m common.security init)")
    for name in (CA_FILE, CERT_FILE, KEY_FILE):
        if not (folder / name).is_file():
            raise SecurityError(f"security folder {folder} has no {name}")
    if (folder / USRPWD_FILE).is_file():
        return RoleFolder(folder, ROUTER, None, None)
    if not (folder / CREDENTIALS_FILE).is_file():
        raise SecurityError(
            f"security folder {folder} has neither {CREDENTIALS_FILE} (a client role) nor {USRPWD_FILE} (the router)"
        )
    user, password = read_credentials(folder / CREDENTIALS_FILE)
    return RoleFolder(folder, user, user, password)

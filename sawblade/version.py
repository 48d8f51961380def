"""The package version (one place; read by the CLI without importing the library)."""

import functools

__version__ = "0.1.0"


@functools.cache
def source_digest():
    """A sha256 digest (16 hex digits) of the package's source files: their paths and contents."""
    import hashlib
    from pathlib import Path

    root = Path(__file__).resolve().parent
    digest = hashlib.sha256()
    for path in sorted(root.rglob("*.py")):
        digest.update(path.relative_to(root).as_posix().encode() + b"\0" + path.read_bytes() + b"\0")
    return digest.hexdigest()[:16]


def code_version():
    """What saved results are tied to: the version and :func:`source_digest` (``"0.1.0+1a2b..."``), so that
    results another code saved (an edited checkout, a commit between releases) are recomputed, not reused."""
    return f"{__version__}+{source_digest()}"


def git_commit():
    """The git commit of the source tree sawblade runs from (None outside a git checkout)."""
    import subprocess
    from pathlib import Path

    try:
        done = subprocess.run(["git", "rev-parse", "HEAD"], cwd=Path(__file__).resolve().parent, capture_output=True,
                              text=True, timeout=5, check=False)
    except (OSError, subprocess.SubprocessError):
        return None
    commit = done.stdout.strip()
    return commit if done.returncode == 0 and commit else None

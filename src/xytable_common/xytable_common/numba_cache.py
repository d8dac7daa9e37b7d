"""numba's on-disk cache of a module whose kernels call kernels of other modules, and a
kernel's compiled entry point (pure: no numba import).

numba checks a cached function against its own source file only: a kernel compiled with a
callee of another module into it would stay the old one after that callee changed.
:func:`drop_stale_cache` removes such a module's cache files when any of its sources changed
(a digest of them is kept beside the cache), before numba reads the cache.
"""
from __future__ import annotations

import hashlib
import os


def drop_stale_cache(module_file: str, sources: list[str]) -> None:
    """Remove ``module_file``'s numba cache when one of ``sources`` (its own file among them)
    has changed since the cache was written."""
    digest = hashlib.sha256(b''.join(open(f, 'rb').read() for f in sources)).hexdigest()
    cache = os.path.join(os.path.dirname(module_file), '__pycache__')
    prefix = os.path.splitext(os.path.basename(module_file))[0] + '.'
    stamp = os.path.join(cache, prefix + 'kernels.sha256')
    try:
        with open(stamp, encoding='ascii') as fh:
            if fh.read() == digest:
                return
    except OSError:
        pass
    try:
        os.makedirs(cache, exist_ok=True)
        for name in os.listdir(cache):
            if name.startswith(prefix) and name.endswith(('.nbi', '.nbc')):
                os.remove(os.path.join(cache, name))
        with open(stamp, 'w', encoding='ascii') as fh:
            fh.write(digest)
    except OSError:              # a read-only install: numba caches elsewhere, or not at all
        pass


def entry_point(dispatcher):
    """The compiled function of a numba dispatcher with one signature, called without the
    dispatcher's type resolution of its arguments (for the controller's nominal sample with
    its 23 arguments 1.2 against 1.8 us a call here), or the dispatcher itself where numba
    does not expose it. The compiled wrapper checks that each argument is a buffer, not its
    dtype: a caller goes through the dispatcher again whenever the arrays it passes are new
    ones, and passes scalars of the types of the first call."""
    try:
        (signature,) = dispatcher.signatures
        return dispatcher.overloads[signature].entry_point
    except (AttributeError, KeyError, ValueError):
        return dispatcher

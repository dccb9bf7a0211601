"""Register apf/Grid-v0 with Gymnasium as soon as both are imported, in either order.

Gymnasium 1.x has no plugin entry point for third-party environments, so `import apfcli`
installs this hook: if Gymnasium is imported already, the id is registered at once;
otherwise a finder on sys.meta_path waits for `import gymnasium` and registers the id right
after Gymnasium's own __init__ has run. Registering only stores entry-point strings, so
nothing of apfcli.gym is imported until an env is made, and `import apfcli` never imports
Gymnasium (it is an optional extra).
"""
from __future__ import annotations

import importlib.abc
import importlib.util
import sys
import warnings

ENV_ID = "apf/Grid-v0"
ENTRY_POINT = "apfcli.gym.env:ApfGridEnv"
VECTOR_ENTRY_POINT = "apfcli.gym.vector:ApfGridVectorEnv"


def register_with(gymnasium) -> None:
    """Register ENV_ID with this Gymnasium module (idempotent)."""
    if ENV_ID not in gymnasium.registry:
        gymnasium.register(id=ENV_ID, entry_point=ENTRY_POINT,
                           vector_entry_point=VECTOR_ENTRY_POINT)


class _Loader(importlib.abc.Loader):
    """Gymnasium's own loader, then the registration."""

    def __init__(self, inner):
        self._inner = inner

    def create_module(self, spec):
        return self._inner.create_module(spec)

    def exec_module(self, module):
        module.__spec__.loader = module.__loader__ = self._inner  # leave no trace in it
        self._inner.exec_module(module)
        try:
            register_with(module)
        except Exception as e:  # never break `import gymnasium` for the user
            warnings.warn(f"apf: could not register {ENV_ID} with Gymnasium ({e!r})", stacklevel=2)


class _AwaitGymnasium(importlib.abc.MetaPathFinder):
    """Finds nothing itself: wraps the loader of the first `import gymnasium`."""

    def find_spec(self, fullname, path=None, target=None):
        if fullname != "gymnasium":
            return None
        uninstall()
        spec = importlib.util.find_spec(fullname)
        if spec is not None and spec.loader is not None:
            spec.loader = _Loader(spec.loader)
        return spec


def install() -> None:
    """Register now if Gymnasium is imported, else when it is (no-op if it is blocked)."""
    if "gymnasium" in sys.modules:
        mod = sys.modules["gymnasium"]
        if mod is not None and hasattr(mod, "registry"):
            register_with(mod)
        return
    if not any(isinstance(f, _AwaitGymnasium) for f in sys.meta_path):
        sys.meta_path.insert(0, _AwaitGymnasium())


def uninstall() -> None:
    """Remove the waiting finder (it removes itself on the first `import gymnasium`)."""
    sys.meta_path[:] = [f for f in sys.meta_path if not isinstance(f, _AwaitGymnasium)]

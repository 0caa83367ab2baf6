"""VLM backends behind one protocol (`vlm_social_nav.vlm.base`), chosen by a spec string.

Each backend module registers itself on import; heavy libraries are imported lazily inside
the backends, so importing this package is cheap.
"""

from vlm_social_nav.vlm.base import (
    VLMBackend,
    VLMConnectionError,
    VLMError,
    VLMHTTPError,
    VLMReply,
    VLMRequest,
    VLMTimeout,
    backend_options_model,
    backend_schemes,
    make_backend,
    register_backend,
)

__all__ = [
    "VLMBackend",
    "VLMConnectionError",
    "VLMError",
    "VLMHTTPError",
    "VLMReply",
    "VLMRequest",
    "VLMTimeout",
    "backend_options_model",
    "backend_schemes",
    "make_backend",
    "register_backend",
]

"""vlm_social_nav: socially aware robot navigation with a VLM's advice inside a DWA planner."""

from vlm_social_nav.secrets import install_log_redaction

__version__ = "0.1.0"

install_log_redaction()  # no log record carries a secret's value (vlm_social_nav.secrets)

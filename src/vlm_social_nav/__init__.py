"""vlm_social_nav: socially aware robot navigation with a VLM's advice inside a DWA planner."""

__version__ = "0.1.0"

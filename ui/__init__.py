"""The viser web app (a later issue)."""

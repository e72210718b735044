"""Reuse: reusing motor commands to learn object interaction (Benureau & Oudeyer)."""

__version__ = "0.1.0"

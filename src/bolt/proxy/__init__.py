"""Semantic simulation proxies (paper §6): decorative panels dropped for the simulation, their
vertices bound to the proxy surface and restored afterwards."""

from .proxy import MAX_BIND_DISTANCE, Proxy, identity_proxy, make_proxy

__all__ = ["MAX_BIND_DISTANCE", "Proxy", "identity_proxy", "make_proxy"]

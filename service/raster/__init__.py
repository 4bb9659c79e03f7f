"""Rasters: georeferencing, in-memory and windowed storage behind one interface, layer
stacks and the registry. No HTTP, no pydantic; imports only :mod:`service.engine` below."""

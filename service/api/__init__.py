"""The HTTP layer: the app factory, its state, pool and middleware, one router and one
schema module per resource, and the one error -> status table. No NumPy math here."""

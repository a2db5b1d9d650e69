"""The HTTP layer: the application factory, dependencies, error mapping and routers."""

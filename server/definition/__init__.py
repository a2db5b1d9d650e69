"""The study definition: a versioned TOML file validated by Pydantic (``schema``, ``loader``)."""

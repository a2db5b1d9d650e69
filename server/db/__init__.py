"""The database: typed models, the engine with its SQLite recipe, and migrations."""

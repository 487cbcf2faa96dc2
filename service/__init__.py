"""The HTTP adapter of backhoe-planner: schemas, routes and error mapping around ``planning``."""

"""Requests to the planning library and its answers back, free of HTTP: the wire schemas
(pydantic), their conversion to the library's problems and from its results, the presets
(scenarios), the answer's shapes (JSON, CSV, ROS) and the settings answers depend on. The
service (``service/``) and the command line (``backhoe_cli/``) are two front ends of it."""

# openapi-python-client's configuration for the served document (docs/clients.md).
# The generator reads JSON, text/* and application/octet-stream answers; the pictures are
# image/svg+xml, which it is told to read as text. No post hooks: the generated code is not
# reformatted (ruff is not needed).
project_name_override: splinetrack-client
package_name_override: splinetrack_client
content_type_overrides:
  image/svg+xml: text/plain
post_hooks: []

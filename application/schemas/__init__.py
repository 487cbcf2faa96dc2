"""Request and response models, split by endpoint and direction; the OpenAPI spec comes from them."""

"""The theory engine: closed forms on the scene output grid."""

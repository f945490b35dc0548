"""Suite-wide settings: hypothesis draws the same examples on every run (CI is reproducible;
a newly found failure is kept in .hypothesis/ and replayed locally)."""

from hypothesis import settings

settings.register_profile("sdanc", derandomize=True, deadline=None)
settings.load_profile("sdanc")

"""Sub-commands beyond build/run/export-ssp: each module here defines
``register(subparsers)`` adding its parser(s) with ``set_defaults(fn=...)``; the CLI
picks up every module of this package."""

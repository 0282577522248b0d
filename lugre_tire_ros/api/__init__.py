"""Reusable logic behind the command-line verbs (one thin file per verb in ``verbs/``).

Each module here does one verb's work with plain values and files, raising UserError for what a
user can fix; the verbs only parse arguments and print.
Guides: doc/offline.md, doc/api.md.
"""

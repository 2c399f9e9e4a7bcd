"""The offline builder: AV2 scenes -> scene-specific anchor set artifacts (SPEC 4, 5, 8).

``config`` (what a build depends on), ``specs`` (the sets and their seeds), ``cache`` (the
stage cache), the four stages ``scan``, ``sample``, ``evaluate`` and ``write``, and
``builder`` (the run that ties them together).
"""

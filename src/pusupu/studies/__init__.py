"""The paper's studies, each one function returning a frozen result with ``to_dict()``.

Every result is a :class:`~pusupu.studies.study.Study`: ``to_dict()`` and a ``table()`` text.
"""

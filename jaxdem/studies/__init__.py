"""Studies behind ``jaxdem report``: cases with exact answers (:mod:`.cases`), error
against run time (:mod:`.error_time`) and the stability matrix (:mod:`.stability`)."""

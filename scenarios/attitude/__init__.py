"""The attitude GNC layer: guidance, navigation, control, the loop that owns them, and the metrics.

Library-grade code (no command line, no files): :mod:`.guidance` (references), :mod:`.navigation`
(the estimate the controllers get), :mod:`.control` (one controller protocol: pptc, MRP feedback,
adaptive DSC, PPC-exp), :mod:`.loop` (sense → navigate → guide → control → actuate → physics → log,
for N satellites, compiled but for ``mj_step``), :mod:`.metrics`, and the scenarios built on them
(:mod:`.scenarios`: ``slew``, ``slew3d``, ``track``, ``open-loop``).
"""

"""mperl: compile a robot's kinematic structure into its controller, parts and firmware.

The command line is ``mperlc``; the same two jobs from Python (:mod:`.api`)::

    import mperl_compiler
    result = mperl_compiler.check("robot.mperl")        # result.summary, or CompileFailed
    mperl_compiler.compile("robot.mperl", "build/")     # writes the build folder
"""

from .api import BuildResult, CheckResult, CompileFailed, check, compile
from .resources import VERSION as __version__

__all__ = ["BuildResult", "CheckResult", "CompileFailed", "__version__", "check", "compile"]

"""mperl: compile a robot's kinematic structure into its controller, parts and firmware.

The command line is ``mperlc``; the same two jobs from Python::

    import mperl_compiler
    mperl_compiler.check("robot.mperl")            # the summary, or CompileFailed
    mperl_compiler.compile("robot.mperl", "build") # writes the build folder
"""

from .resources import VERSION as __version__

__all__ = ["__version__"]

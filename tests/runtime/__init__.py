"""Tests of the runtime (``mperl_compiler/runtime``) and the generated controller."""

"""Tasks built on the beetle (arena, path, observation, reward); installed as ``beetle_sim.envs``.

The sine-path navigation task lands with issue 4; this package exists now so the import
namespace is fixed from the start.
"""

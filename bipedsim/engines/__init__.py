"""The two engines, which never import each other: the idealized hybrid model (`hybrid`: rigid
impacts, solve_ivp events) and the MuJoCo loop (`mujoco`: soft contact, events from the domain table)."""

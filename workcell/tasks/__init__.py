"""Scripted demonstrations: suture-handling tasks performed headless through the Phantom devices.

A task is a sequence of primitives (phases) for both arms; a scripted operator plays it with
seeded variation (task frame, speed, path shape, tremor, pauses), every phase is labelled with
its name and time span for evaluation, and the task's success is measured in the simulation.
"""

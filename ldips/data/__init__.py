"""The data stage: demonstrations (CSV and imported formats) -> column tables,
and how programs are scored on them (accuracy, folds by episode, explanations).
Imports the language stage only.
"""

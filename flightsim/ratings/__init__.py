"""The pilot's ratings of a flight, as the thesis took them (Gutridge, Section 5.3.1, Fig. 5.1):
the rating scale's seven attributes (Table 5.7's columns) and the seven questions of the
questionnaire (Table 5.8's rows), asked in the terminal (:mod:`.ask`), kept in the recording's
MCAP metadata (:mod:`.store`) and gathered from a folder of recordings into the table the fidelity
validation reads beside the thesis's own ratings (``pilot_overall``, ``pilot_smoothness``, ...).

The scale and the questions are data (:mod:`.scale`); nothing here imports numpy or numba.
"""

"""armrobot: closed-chain multibody models of a Kinarm exoskeleton and a human arm.

Data flows one way: a declarative model description (:mod:`armrobot.models`) is
turned into an Exudyn plant (:mod:`armrobot.plant`), which the packagings (FMUs,
exports) wrap. Trials and channel conventions live in :mod:`armrobot.data`.
"""

__version__ = "0.1.0"

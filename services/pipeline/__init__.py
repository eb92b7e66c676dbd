"""The composition layer above the three services: their pure payload steps joined into one offline
chain (``chain.py``), the scoring of that chain on synthetic scenes (``scoring.py``) and the
``python -m services.pipeline evaluate`` command. The services never import this package; it may
import all of them."""

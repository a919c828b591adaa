"""The Hydra configs of the ``python -m upn_trl.<verb>`` entry points (yaml files only).

A package so that Hydra's ``pkg://upn_trl.configs`` search path finds the folder in any install
(:mod:`upn_trl.config_path`); ``setup.cfg``'s ``package_data`` ships the yaml files.
"""

"""Scripted motions and demonstrations."""


def record_default_demos(env_id, env_kwargs, n_episodes=20, seed=0):
    """See :func:`dynacloth.demos.recording.record_default_demos` (imported lazily: it needs gymnasium)."""
    from dynacloth.demos.recording import record_default_demos as record

    return record(env_id, env_kwargs, n_episodes=n_episodes, seed=seed)

"""Request dependencies: the store, the engine, and the calling user (API key)."""
from __future__ import annotations

from typing import Optional

from fastapi import Depends, HTTPException, Request, Security
from fastapi.security import APIKeyHeader, HTTPAuthorizationCredentials, HTTPBearer

from ..core.settings import Settings
from ..jobs.models import User
from ..jobs.store import Store


# ``async``: a plain ``def`` dependency runs in the thread pool, a hand-over each way on every
# request for what is an attribute read
async def get_settings(request: Request) -> Settings:
    return request.app.state.settings


async def get_store(request: Request) -> Store:
    return request.app.state.store


#: The two ways to send a key, declared so the OpenAPI has ``securitySchemes`` (``/docs`` then
#: has an Authorize button); neither refuses by itself: :func:`current_user` decides.
API_KEY_HEADER = APIKeyHeader(name="X-API-Key", auto_error=False, scheme_name="ApiKey",
                              description="API key from `trackvib users add NAME` (required unless the server "
                                          "binds loopback without keys)")
BEARER = HTTPBearer(auto_error=False, scheme_name="Bearer", description="The same API key as `Authorization: Bearer KEY`")


async def current_user(request: Request, store: Store = Depends(get_store),
                 _key: Optional[str] = Security(API_KEY_HEADER),
                 _bearer: Optional[HTTPAuthorizationCredentials] = Security(BEARER)) -> User:
    """The user of the request: ``X-API-Key`` or ``Authorization: Bearer <key>``.

    Without a key, when keys are not required (embedded default on loopback), the local
    user. A wrong key is always 401.
    """
    key = request.headers.get("x-api-key")
    auth = request.headers.get("authorization", "")
    if not key and auth.lower().startswith("bearer "):
        key = auth[7:].strip()
    settings: Settings = request.app.state.settings
    if key:
        import asyncio
        u = await asyncio.to_thread(store.user_by_key, key)  # the database: off the event loop
        if u is None:
            raise HTTPException(401, "api key: unknown key", headers={"WWW-Authenticate": "Bearer"})
        return u
    if settings.keys_required:
        raise HTTPException(401, "api key: this server requires an API key (header X-API-Key); "
                                 "create one with `trackvib users add NAME`",
                            headers={"WWW-Authenticate": "Bearer"})
    return request.app.state.local_user

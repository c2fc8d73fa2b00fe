"""recruitment panels: per-study URL parameters and redirects, per-session captured parameters

Revision ID: 0004
Revises: 0003
Create Date: 2026-12-15 15:40:00
"""

from __future__ import annotations

import sqlalchemy as sa
from alembic import op

revision = '0004'
down_revision = '0003'
branch_labels = None
depends_on = None


def upgrade() -> None:
    # existing studies get {} (read as the defaults of schemas.RecruitmentSettings), sessions {}
    op.add_column('studies', sa.Column('recruitment', sa.JSON(), nullable=False, server_default=sa.text("'{}'")))
    op.add_column('sessions', sa.Column('url_params', sa.JSON(), nullable=False, server_default=sa.text("'{}'")))


def downgrade() -> None:
    with op.batch_alter_table('sessions') as b:
        b.drop_column('url_params')
    with op.batch_alter_table('studies') as b:
        b.drop_column('recruitment')

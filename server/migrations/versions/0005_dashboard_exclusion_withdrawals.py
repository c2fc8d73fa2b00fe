"""study dashboard: exclusion thresholds per study; audit of deleted (withdrawn) sessions

Revision ID: 0005
Revises: 0004
Create Date: 2026-12-15 16:00:00
"""

from __future__ import annotations

import sqlalchemy as sa
from alembic import op

revision = '0005'
down_revision = '0004'
branch_labels = None
depends_on = None


def upgrade() -> None:
    op.add_column('studies', sa.Column('exclusion', sa.JSON(), nullable=False, server_default=sa.text("'{}'")))
    op.create_table('withdrawals',
    sa.Column('id', sa.Integer(), nullable=False),
    sa.Column('study_id', sa.Integer(), nullable=False),
    sa.Column('session_id', sa.Integer(), nullable=False),
    sa.Column('researcher_id', sa.Integer(), nullable=False),
    sa.Column('researcher_name', sa.String(length=100), nullable=False),
    sa.Column('deleted_at', sa.DateTime(timezone=True), nullable=False),
    sa.Column('reason', sa.String(length=500), nullable=False),
    sa.Column('session_started_at', sa.DateTime(timezone=True), nullable=True),
    sa.Column('n_samples', sa.Integer(), nullable=False),
    sa.Column('n_markers', sa.Integer(), nullable=False),
    sa.Column('n_fixations', sa.Integer(), nullable=False),
    sa.PrimaryKeyConstraint('id')
    )
    op.create_index('ix_withdrawals_study_id', 'withdrawals', ['study_id'], unique=False)


def downgrade() -> None:
    op.drop_index('ix_withdrawals_study_id', table_name='withdrawals')
    op.drop_table('withdrawals')
    with op.batch_alter_table('studies') as b:
        b.drop_column('exclusion')

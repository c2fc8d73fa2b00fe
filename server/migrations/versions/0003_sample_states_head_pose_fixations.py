"""one sample-state vocabulary; head pose per sample; fixations table

Revision ID: 0003
Revises: 0002
Create Date: 2026-12-15 15:30:00
"""

from __future__ import annotations

import sqlalchemy as sa
from alembic import op

revision = '0003'
down_revision = '0002'
branch_labels = None
depends_on = None

#: old wire state -> the tracker's state (schemas.LEGACY_STATES)
RENAMES = {'open': 'ok', 'closed': 'blink', 'lost': 'noFace'}
HEAD_COLUMNS = ('head_yaw_deg', 'head_pitch_deg', 'head_roll_deg', 'head_x_cm', 'head_y_cm', 'head_z_cm')


def upgrade() -> None:
    if op.get_bind().dialect.name != 'sqlite':  # SQLite does not enforce VARCHAR lengths
        op.alter_column('gaze_samples', 'state', type_=sa.String(length=16), existing_type=sa.String(length=10))
    for old, new in RENAMES.items():
        op.execute(sa.text('UPDATE gaze_samples SET state = :new WHERE state = :old').bindparams(new=new, old=old))
    for col in HEAD_COLUMNS:
        op.add_column('gaze_samples', sa.Column(col, sa.Float(), nullable=True))
    op.add_column('ingest_batches', sa.Column('n_fixations', sa.Integer(), nullable=False, server_default='0'))
    op.create_table('fixations',
    sa.Column('id', sa.BigInteger().with_variant(sa.Integer(), 'sqlite'), nullable=False),
    sa.Column('session_id', sa.Integer(), nullable=False),
    sa.Column('seq', sa.Integer(), nullable=False),
    sa.Column('idx', sa.Integer(), nullable=False),
    sa.Column('fixation_id', sa.Integer(), nullable=False),
    sa.Column('onset_ms', sa.Float(), nullable=False),
    sa.Column('duration_ms', sa.Float(), nullable=False),
    sa.Column('x', sa.Float(), nullable=False),
    sa.Column('y', sa.Float(), nullable=False),
    sa.Column('n_samples', sa.Integer(), nullable=False),
    sa.ForeignKeyConstraint(['session_id'], ['sessions.id'], ondelete='CASCADE'),
    sa.PrimaryKeyConstraint('id'),
    sa.UniqueConstraint('session_id', 'seq', 'idx', name='uq_fixation_session_seq_idx')
    )
    op.create_index('ix_fixations_session_t', 'fixations', ['session_id', 'onset_ms'], unique=False)


def downgrade() -> None:
    op.drop_index('ix_fixations_session_t', table_name='fixations')
    op.drop_table('fixations')
    with op.batch_alter_table('ingest_batches') as b:
        b.drop_column('n_fixations')
    with op.batch_alter_table('gaze_samples') as b:
        for col in HEAD_COLUMNS:
            b.drop_column(col)
    for old, new in RENAMES.items():
        op.execute(sa.text('UPDATE gaze_samples SET state = :old WHERE state = :new').bindparams(new=new, old=old))
    op.execute(sa.text("UPDATE gaze_samples SET state = 'lost' WHERE state = 'uncalibrated'"))

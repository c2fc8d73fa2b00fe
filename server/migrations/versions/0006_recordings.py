"""consented webcam recordings: per-study recording settings, recordings and their chunks, deletion audit

Revision ID: 0006
Revises: 0005
Create Date: 2026-12-15 17:40:00
"""

from __future__ import annotations

import sqlalchemy as sa
from alembic import op

revision = '0006'
down_revision = '0005'
branch_labels = None
depends_on = None


def upgrade() -> None:
    # existing studies get {} (read as the defaults of schemas.RecordingSettings: recording off)
    op.add_column('studies', sa.Column('recording', sa.JSON(), nullable=False, server_default=sa.text("'{}'")))
    op.create_table('recordings',
    sa.Column('id', sa.Integer(), nullable=False),
    sa.Column('study_id', sa.Integer(), nullable=False),
    sa.Column('session_id', sa.Integer(), nullable=False),
    sa.Column('uid', sa.String(length=64), nullable=False),
    sa.Column('state', sa.String(length=16), nullable=False),
    sa.Column('bytes', sa.BigInteger(), nullable=False),
    sa.Column('n_chunks', sa.Integer(), nullable=False),
    sa.Column('mime_type', sa.String(length=100), nullable=False),
    sa.Column('consent', sa.JSON(), nullable=False),
    sa.Column('screen', sa.JSON(), nullable=False),
    sa.Column('device', sa.JSON(), nullable=False),
    sa.Column('sha256', sa.String(length=64), nullable=True),
    sa.Column('n_frames', sa.Integer(), nullable=True),
    sa.Column('timeline_file', sa.String(length=100), nullable=True),
    sa.Column('created_at', sa.DateTime(timezone=True), nullable=False),
    sa.Column('completed_at', sa.DateTime(timezone=True), nullable=True),
    sa.ForeignKeyConstraint(['session_id'], ['sessions.id'], ondelete='CASCADE'),
    sa.ForeignKeyConstraint(['study_id'], ['studies.id'], ondelete='CASCADE'),
    sa.PrimaryKeyConstraint('id'),
    sa.UniqueConstraint('session_id', 'uid', name='uq_recording_session_uid')
    )
    op.create_index('ix_recordings_study_id', 'recordings', ['study_id'], unique=False)
    op.create_index('ix_recordings_session_id', 'recordings', ['session_id'], unique=False)
    op.create_index('ix_recordings_created_at', 'recordings', ['created_at'], unique=False)
    op.create_table('recording_chunks',
    sa.Column('id', sa.BigInteger().with_variant(sa.Integer(), 'sqlite'), nullable=False),
    sa.Column('recording_id', sa.Integer(), nullable=False),
    sa.Column('index', sa.Integer(), nullable=False),
    sa.Column('sha256', sa.String(length=64), nullable=False),
    sa.Column('bytes', sa.Integer(), nullable=False),
    sa.Column('received_at', sa.DateTime(timezone=True), nullable=False),
    sa.ForeignKeyConstraint(['recording_id'], ['recordings.id'], ondelete='CASCADE'),
    sa.PrimaryKeyConstraint('id'),
    sa.UniqueConstraint('recording_id', 'index', name='uq_chunk_recording_index')
    )
    op.create_table('recording_deletions',
    sa.Column('id', sa.Integer(), nullable=False),
    sa.Column('study_id', sa.Integer(), nullable=False),
    sa.Column('session_id', sa.Integer(), nullable=False),
    sa.Column('cause', sa.String(length=20), nullable=False),
    sa.Column('researcher_id', sa.Integer(), nullable=True),
    sa.Column('researcher_name', sa.String(length=100), nullable=False),
    sa.Column('deleted_at', sa.DateTime(timezone=True), nullable=False),
    sa.Column('reason', sa.String(length=500), nullable=False),
    sa.Column('n_recordings', sa.Integer(), nullable=False),
    sa.Column('bytes', sa.BigInteger(), nullable=False),
    sa.PrimaryKeyConstraint('id')
    )
    op.create_index('ix_recording_deletions_study_id', 'recording_deletions', ['study_id'], unique=False)


def downgrade() -> None:
    op.drop_index('ix_recording_deletions_study_id', table_name='recording_deletions')
    op.drop_table('recording_deletions')
    op.drop_table('recording_chunks')
    op.drop_index('ix_recordings_created_at', table_name='recordings')
    op.drop_index('ix_recordings_session_id', table_name='recordings')
    op.drop_index('ix_recordings_study_id', table_name='recordings')
    op.drop_table('recordings')
    with op.batch_alter_table('studies') as b:
        b.drop_column('recording')

name: team_events
